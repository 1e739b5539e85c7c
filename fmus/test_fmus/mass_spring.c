/* Test FMU (FMI 2.0 co-simulation): one mass on a wall spring and damper, with a coupling
 * spring to a prescribed displacement input u and an external force input f_in.
 *
 *   m x'' = -k_wall x - c_wall x' + k_couple (u - x) + f_in
 *
 * Outputs: x [m], v [m/s], f_out = k_couple (x - u) [N], the force the coupling spring exerts
 * on the body whose displacement is u. method = 0: classical Runge-Kutta with n_substeps
 * substeps, inputs held at the set value or, when input derivatives were set, linear in time
 * from the set value (FMI 2.0 meaning); method = 1: one backward-Euler step that reads the
 * inputs as end-of-step values. Integer and Boolean pass-through variables exercise
 * non-Real connections. The directional derivative is the sensitivity of the end-of-step
 * outputs to the end-of-step inputs of the last step.
 *
 * Fault injection:
 * - fail_time >= 0 makes fmi2DoStep return fail_status (1 = fmi2Warning, 2 = fmi2Discard,
 *   3 = fmi2Error, 4 = fmi2Fatal) for every step ending after fail_time and, if fail_until >= 0,
 *   no later than fail_until; with max_step > 0 only steps longer than max_step fail (a
 *   discard that a smaller step avoids). A refused step leaves the state unchanged.
 * - bad_time >= 0 sets the displacement to bad_value (NaN or infinity) at the end of the
 *   first step ending after bad_time, as a diverging integrator would.
 * - After fmi2Fatal every further call is a violation of FMI 2.0: it is reported through the
 *   logger ("<function> called after fmi2Fatal") and refused with fmi2Fatal.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

enum { R_M, R_KW, R_CW, R_KC, R_X0, R_V0, R_FAIL_T, R_FAIL_UNTIL, R_MAX_STEP, R_BAD_T,
       R_U = 10, R_F, R_X = 20, R_V, R_FOUT, R_BAD_VALUE = 30 };
enum { I_METHOD, I_NSUB, I_FAIL_STATUS, I_COUNTER, I_TAG_IN, I_TAG_OUT };
enum { B_FLAG_IN, B_FLAG_OUT, B_POSITIVE };

typedef struct {
    double t, x, v, u, f, du, df;   /* time, state, inputs, input slopes */
    double t0, x0s, v0s, h0;        /* start of the last step (for derivatives) */
    int counter, tag, flag;
} State;

typedef struct {
    double m, kw, cw, kc, x0, v0, fail_t, fail_until, max_step, bad_t, bad_value;
    int method, nsub, fail_status, fatal;
    State s;
    fmi2CallbackFunctions cb;
    char name[128];
} Model;

static void log_msg(Model *c, fmi2Status st, const char *msg) {
    if (c->cb.logger) c->cb.logger(c->cb.componentEnvironment, c->name, st, "error", msg);
}

/* True (and reported) when the instance already returned fmi2Fatal. */
static int after_fatal(fmi2Component c, const char *function) {
    Model *m = (Model *)c;
    if (!m || !m->fatal) return 0;
    char msg[160];
    snprintf(msg, sizeof msg, "%s called after fmi2Fatal", function);
    log_msg(m, fmi2Fatal, msg);
    return 1;
}

#define GUARD(c, name) do { if (after_fatal((c), (name))) return fmi2Fatal; } while (0)

static double accel(const Model *c, double x, double v, double u, double f) {
    return (-c->kw * x - c->cw * v + c->kc * (u - x) + f) / c->m;
}

/* Advance (x, v) from t over h with inputs u, f (values at t for RK4 with slopes, else held or
 * end-of-step values) and slopes du, df. */
static void advance(const Model *c, double h, double u, double f, double du, double df,
                    double *x, double *v) {
    if (c->method == 1) {
        double ue = u + du * h, fe = f + df * h, K = c->kw + c->kc;
        double v1 = (c->m * *v / h - K * *x + c->kc * ue + fe) / (c->m / h + c->cw + h * K);
        *x = *x + h * v1;
        *v = v1;
        return;
    }
    int n = c->nsub > 0 ? c->nsub : 1;
    double dt = h / n;
    for (int i = 0; i < n; i++) {
        double tau = i * dt, X = *x, V = *v;
        double ua = u + du * tau, ub = u + du * (tau + 0.5 * dt), uc = u + du * (tau + dt);
        double fa = f + df * tau, fb = f + df * (tau + 0.5 * dt), fc = f + df * (tau + dt);
        double k1x = V, k1v = accel(c, X, V, ua, fa);
        double k2x = V + 0.5 * dt * k1v, k2v = accel(c, X + 0.5 * dt * k1x, k2x, ub, fb);
        double k3x = V + 0.5 * dt * k2v, k3v = accel(c, X + 0.5 * dt * k2x, k3x, ub, fb);
        double k4x = V + dt * k3v, k4v = accel(c, X + dt * k3x, k4x, uc, fc);
        *x = X + dt / 6.0 * (k1x + 2 * k2x + 2 * k3x + k4x);
        *v = V + dt / 6.0 * (k1v + 2 * k2v + 2 * k3v + k4v);
    }
}

static double end_input(const State *s, double value, double slope) {
    return value + slope * (s->t - s->t0);
}

static double real_value(const Model *c, fmi2ValueReference vr, int *ok) {
    const State *s = &c->s;
    *ok = 1;
    switch (vr) {
    case R_M: return c->m;
    case R_KW: return c->kw;
    case R_CW: return c->cw;
    case R_KC: return c->kc;
    case R_X0: return c->x0;
    case R_V0: return c->v0;
    case R_FAIL_T: return c->fail_t;
    case R_FAIL_UNTIL: return c->fail_until;
    case R_MAX_STEP: return c->max_step;
    case R_BAD_T: return c->bad_t;
    case R_BAD_VALUE: return c->bad_value;
    case R_U: return s->u;
    case R_F: return s->f;
    case R_X: return s->x;
    case R_V: return s->v;
    case R_FOUT: return c->kc * (s->x - end_input(s, s->u, s->du));
    }
    *ok = 0;
    return 0.0;
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String x[]) {
    GUARD(c, "fmi2SetDebugLogging");
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                              fmi2String resources, const fmi2CallbackFunctions *cb,
                              fmi2Boolean visible, fmi2Boolean logging) {
    if (type != fmi2CoSimulation) return NULL;
    Model *c = (Model *)calloc(1, sizeof(Model));
    if (!c) return NULL;
    c->m = 1.0; c->kw = 1.0; c->cw = 0.0; c->kc = 0.0; c->x0 = 0.0; c->v0 = 0.0;
    c->fail_t = -1.0; c->fail_until = -1.0; c->max_step = 0.0; c->bad_t = -1.0;
    c->method = 0; c->nsub = 10; c->fail_status = 3;
    if (cb) c->cb = *cb;
    strncpy(c->name, name ? name : "", sizeof(c->name) - 1);
    return c;
}

void fmi2FreeInstance(fmi2Component c) {
    if (after_fatal(c, "fmi2FreeInstance")) return;
    free(c);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDef, fmi2Real tol,
                               fmi2Real start, fmi2Boolean stopDef, fmi2Real stop) {
    GUARD(c, "fmi2SetupExperiment");
    ((Model *)c)->s.t = start;
    ((Model *)c)->s.t0 = start;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    GUARD(c, "fmi2EnterInitializationMode");
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    GUARD(c, "fmi2ExitInitializationMode");
    Model *m = (Model *)c;
    m->s.x = m->x0;
    m->s.v = m->v0;
    m->s.x0s = m->x0;
    m->s.v0s = m->v0;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) { GUARD(c, "fmi2Terminate"); return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) { GUARD(c, "fmi2Reset"); return fmi2OK; }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    GUARD(c, "fmi2GetReal");
    int ok;
    for (size_t i = 0; i < n; i++) {
        v[i] = real_value((Model *)c, vr[i], &ok);
        if (!ok) return fmi2Error;
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          fmi2Integer v[]) {
    GUARD(c, "fmi2GetInteger");
    Model *m = (Model *)c;
    for (size_t i = 0; i < n; i++) {
        switch (vr[i]) {
        case I_METHOD: v[i] = m->method; break;
        case I_NSUB: v[i] = m->nsub; break;
        case I_FAIL_STATUS: v[i] = m->fail_status; break;
        case I_COUNTER: v[i] = m->s.counter; break;
        case I_TAG_IN: case I_TAG_OUT: v[i] = m->s.tag; break;
        default: return fmi2Error;
        }
    }
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          fmi2Boolean v[]) {
    GUARD(c, "fmi2GetBoolean");
    Model *m = (Model *)c;
    for (size_t i = 0; i < n; i++) {
        switch (vr[i]) {
        case B_FLAG_IN: case B_FLAG_OUT: v[i] = m->s.flag; break;
        case B_POSITIVE: v[i] = m->s.x > 0.0; break;
        default: return fmi2Error;
        }
    }
    return fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                         fmi2String v[]) {
    GUARD(c, "fmi2GetString");
    return n ? fmi2Error : fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                       const fmi2Real v[]) {
    GUARD(c, "fmi2SetReal");
    Model *m = (Model *)c;
    for (size_t i = 0; i < n; i++) {
        switch (vr[i]) {
        case R_M: m->m = v[i]; break;
        case R_KW: m->kw = v[i]; break;
        case R_CW: m->cw = v[i]; break;
        case R_KC: m->kc = v[i]; break;
        case R_X0: m->x0 = v[i]; break;
        case R_V0: m->v0 = v[i]; break;
        case R_FAIL_T: m->fail_t = v[i]; break;
        case R_FAIL_UNTIL: m->fail_until = v[i]; break;
        case R_MAX_STEP: m->max_step = v[i]; break;
        case R_BAD_T: m->bad_t = v[i]; break;
        case R_BAD_VALUE: m->bad_value = v[i]; break;
        case R_U: m->s.u = v[i]; m->s.du = 0.0; break;
        case R_F: m->s.f = v[i]; m->s.df = 0.0; break;
        default: return fmi2Error;
        }
    }
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Integer v[]) {
    GUARD(c, "fmi2SetInteger");
    Model *m = (Model *)c;
    for (size_t i = 0; i < n; i++) {
        switch (vr[i]) {
        case I_METHOD: m->method = v[i]; break;
        case I_NSUB: m->nsub = v[i]; break;
        case I_FAIL_STATUS: m->fail_status = v[i]; break;
        case I_TAG_IN: m->s.tag = v[i]; break;
        default: return fmi2Error;
        }
    }
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Boolean v[]) {
    GUARD(c, "fmi2SetBoolean");
    Model *m = (Model *)c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != B_FLAG_IN) return fmi2Error;
        m->s.flag = v[i] ? 1 : 0;
    }
    return fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                         const fmi2String v[]) {
    GUARD(c, "fmi2SetString");
    return n ? fmi2Error : fmi2OK;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state) {
    GUARD(c, "fmi2GetFMUstate");
    if (*state == NULL) *state = malloc(sizeof(State));
    if (*state == NULL) return fmi2Error;
    memcpy(*state, &((Model *)c)->s, sizeof(State));
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) {
    GUARD(c, "fmi2SetFMUstate");
    if (state == NULL) return fmi2Error;
    memcpy(&((Model *)c)->s, state, sizeof(State));
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state) {
    GUARD(c, "fmi2FreeFMUstate");
    free(*state);
    *state = NULL;
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *size) {
    GUARD(c, "fmi2SerializedFMUstateSize");
    return fmi2Error;
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) {
    GUARD(c, "fmi2SerializeFMUstate");
    return fmi2Error;
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n,
                                   fmi2FMUstate *s) {
    GUARD(c, "fmi2DeSerializeFMUstate");
    return fmi2Error;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vU[],
                                        size_t nU, const fmi2ValueReference vK[], size_t nK,
                                        const fmi2Real dvK[], fmi2Real dvU[]) {
    GUARD(c, "fmi2GetDirectionalDerivative");
    Model *m = (Model *)c;
    const State *s = &m->s;
    double du = 0.0, df = 0.0;
    for (size_t k = 0; k < nK; k++) {
        if (vK[k] == R_U) du += dvK[k];
        else if (vK[k] == R_F) df += dvK[k];
        else return fmi2Error;
    }
    /* the step is affine in the inputs: difference of two steps from the stored start */
    double xa = s->x0s, va = s->v0s;
    if (s->h0 > 0.0) {
        double xb = xa, vb = va;
        advance(m, s->h0, s->u, s->f, s->du, s->df, &xa, &va);
        advance(m, s->h0, s->u + du, s->f + df, s->du, s->df, &xb, &vb);
        xa = xb - xa;
        va = vb - va;
    } else {
        xa = va = 0.0;
    }
    for (size_t i = 0; i < nU; i++) {
        switch (vU[i]) {
        case R_X: dvU[i] = xa; break;
        case R_V: dvU[i] = va; break;
        case R_FOUT: dvU[i] = m->kc * (xa - du); break;
        default: return fmi2Error;
        }
    }
    return fmi2OK;
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                       size_t n, const fmi2Integer order[],
                                       const fmi2Real v[]) {
    GUARD(c, "fmi2SetRealInputDerivatives");
    Model *m = (Model *)c;
    for (size_t i = 0; i < n; i++) {
        if (order[i] != 1) return fmi2Error;
        if (vr[i] == R_U) m->s.du = v[i];
        else if (vr[i] == R_F) m->s.df = v[i];
        else return fmi2Error;
    }
    return fmi2OK;
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t n, const fmi2Integer order[], fmi2Real v[]) {
    GUARD(c, "fmi2GetRealOutputDerivatives");
    return fmi2Error;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior) {
    GUARD(c, "fmi2DoStep");
    Model *m = (Model *)c;
    State *s = &m->s;
    double end = t + h;
    int in_window = m->fail_t >= 0.0 && end > m->fail_t + 1e-12
                    && (m->fail_until < 0.0 || end <= m->fail_until + 1e-12);
    if (in_window && (m->max_step <= 0.0 || h > m->max_step * (1.0 + 1e-12))) {
        char msg[160];
        snprintf(msg, sizeof msg, "injected failure in the step from t = %g over h = %g", t, h);
        log_msg(m, (fmi2Status)m->fail_status, msg);
        if (m->fail_status == fmi2Fatal) m->fatal = 1;
        return (fmi2Status)m->fail_status;
    }
    int was_before = m->bad_t >= 0.0 && s->t <= m->bad_t + 1e-12;
    s->t0 = t; s->x0s = s->x; s->v0s = s->v; s->h0 = h;
    advance(m, h, s->u, s->f, s->du, s->df, &s->x, &s->v);
    if (was_before && end > m->bad_t + 1e-12) s->x = m->bad_value;
    s->t = t + h;
    s->counter += 1;
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) { GUARD(c, "fmi2CancelStep"); return fmi2Error; }

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *v) {
    GUARD(c, "fmi2GetStatus");
    return fmi2Discard;
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v) {
    GUARD(c, "fmi2GetRealStatus");
    if (k != fmi2LastSuccessfulTime) return fmi2Discard;
    *v = ((Model *)c)->s.t;
    return fmi2OK;
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer *v) {
    GUARD(c, "fmi2GetIntegerStatus");
    return fmi2Discard;
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v) {
    GUARD(c, "fmi2GetBooleanStatus");
    return fmi2Discard;
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String *v) {
    GUARD(c, "fmi2GetStringStatus");
    return fmi2Discard;
}
