/* Test FMU (FMI 3.0 co-simulation): the mass-spring model of mass_spring.c behind the FMI 3.0
 * interface, for the master's FMI 3 support.
 *
 *   m x'' = -k_wall x - c_wall x' + k_couple (u - x) + f_in
 *
 * Outputs: x [m], v [m/s], f_out = k_couple (x - u) [N]. method = 0: classical Runge-Kutta
 * with n_substeps substeps, inputs held at the set value; method = 1: one backward-Euler
 * step that reads the inputs as end-of-step values. The arithmetic is that of mass_spring.c
 * operation for operation, so both FMUs give bitwise the same trajectories. Int32 and
 * Boolean pass-through variables exercise non-Float64 connections. The directional
 * derivative is the sensitivity of the end-of-step outputs to the end-of-step inputs of the
 * last step. FMU states are copies of the State struct (fmi3GetFMUState/SetFMUState).
 *
 * Value references are unique across all types (FMI 3.0): Float64 0-22, Int32 40-45, Int64
 * 46 (counter64, the step counter again, for a non-Int32 transfer), Boolean 50-52, the
 * independent variable time 60.
 *
 * Fault injection:
 * - fail_time >= 0 makes fmi3DoStep return fail_status (1 = fmi3Warning, 2 = fmi3Discard,
 *   3 = fmi3Error, 4 = fmi3Fatal) for every step ending after fail_time and, if
 *   fail_until >= 0, no later than fail_until; with max_step > 0 only steps longer than
 *   max_step fail (as in mass_spring.c). A refused step leaves the state unchanged and
 *   reports lastSuccessfulTime = the step's start.
 * - terminate_time >= 0 makes the first step ending after it return fmi3OK with
 *   terminateSimulation = true (the model asks the importer to stop).
 * Only the co-simulation interface is implemented: model exchange, scheduled execution,
 * clocks, the other integer and float types (but the Int64 getter) and serialisation return
 * NULL or fmi3Error.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"

enum { R_M, R_KW, R_CW, R_KC, R_X0, R_V0, R_FAIL_T, R_FAIL_UNTIL, R_MAX_STEP, R_TERM_T,
       R_U = 10, R_F, R_X = 20, R_V, R_FOUT };
enum { I_METHOD = 40, I_NSUB, I_FAIL_STATUS, I_COUNTER, I_TAG_IN, I_TAG_OUT, L_COUNTER };
enum { B_FLAG_IN = 50, B_FLAG_OUT, B_POSITIVE };
enum { R_TIME = 60 };

typedef struct {
    double t, x, v, u, f;           /* time, state, inputs */
    double t0, x0s, v0s, h0;        /* start of the last step (for derivatives) */
    int counter, tag, flag;
} State;

typedef struct {
    double m, kw, cw, kc, x0, v0, fail_t, fail_until, max_step, term_t;
    int method, nsub, fail_status;
    State s;
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback logger;
} Model;

static void log_msg(Model *c, fmi3Status st, const char *msg) {
    if (c->logger) c->logger(c->env, st, "error", msg);
}

static double accel(const Model *c, double x, double v, double u, double f) {
    return (-c->kw * x - c->cw * v + c->kc * (u - x) + f) / c->m;
}

/* Advance (x, v) over h with the inputs u, f (held, or end-of-step values for method 1). The
 * expressions repeat those of mass_spring.c with zero input slopes. */
static void advance(const Model *c, double h, double u, double f, double *x, double *v) {
    const double du = 0.0, df = 0.0;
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

static double real_value(const Model *c, fmi3ValueReference vr, int *ok) {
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
    case R_TERM_T: return c->term_t;
    case R_U: return s->u;
    case R_F: return s->f;
    case R_X: return s->x;
    case R_V: return s->v;
    case R_FOUT: return c->kc * (s->x - s->u);
    case R_TIME: return s->t;
    }
    *ok = 0;
    return 0.0;
}

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean on, size_t n,
                               const fmi3String categories[]) {
    return fmi3OK;
}

fmi3Instance fmi3InstantiateCoSimulation(
    fmi3String name, fmi3String token, fmi3String resources, fmi3Boolean visible,
    fmi3Boolean logging, fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
    const fmi3ValueReference required[], size_t nRequired, fmi3InstanceEnvironment env,
    fmi3LogMessageCallback logger, fmi3IntermediateUpdateCallback update) {
    Model *c = (Model *)calloc(1, sizeof(Model));
    if (!c) return NULL;
    c->m = 1.0; c->kw = 1.0; c->cw = 0.0; c->kc = 0.0; c->x0 = 0.0; c->v0 = 0.0;
    c->fail_t = -1.0; c->fail_until = -1.0; c->max_step = 0.0; c->term_t = -1.0;
    c->method = 0; c->nsub = 10; c->fail_status = 3;
    c->env = env;
    c->logger = logger;
    return c;
}

void fmi3FreeInstance(fmi3Instance c) { free(c); }

fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean tolDef, fmi3Float64 tol,
                                       fmi3Float64 start, fmi3Boolean stopDef,
                                       fmi3Float64 stop) {
    ((Model *)c)->s.t = start;
    ((Model *)c)->s.t0 = start;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance c) {
    Model *m = (Model *)c;
    m->s.x = m->x0;
    m->s.v = m->v0;
    m->s.x0s = m->x0;
    m->s.v0s = m->v0;
    return fmi3OK;
}

fmi3Status fmi3EnterStepMode(fmi3Instance c) { return fmi3OK; }
fmi3Status fmi3Terminate(fmi3Instance c) { return fmi3OK; }
fmi3Status fmi3Reset(fmi3Instance c) { return fmi3OK; }

fmi3Status fmi3GetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                          fmi3Float64 v[], size_t nValues) {
    int ok;
    if (nValues != n) return fmi3Error;
    for (size_t i = 0; i < n; i++) {
        v[i] = real_value((Model *)c, vr[i], &ok);
        if (!ok) return fmi3Error;
    }
    return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                          const fmi3Float64 v[], size_t nValues) {
    Model *m = (Model *)c;
    if (nValues != n) return fmi3Error;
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
        case R_TERM_T: m->term_t = v[i]; break;
        case R_U: m->s.u = v[i]; break;
        case R_F: m->s.f = v[i]; break;
        default: return fmi3Error;
        }
    }
    return fmi3OK;
}

fmi3Status fmi3GetInt32(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                        fmi3Int32 v[], size_t nValues) {
    Model *m = (Model *)c;
    if (nValues != n) return fmi3Error;
    for (size_t i = 0; i < n; i++) {
        switch (vr[i]) {
        case I_METHOD: v[i] = m->method; break;
        case I_NSUB: v[i] = m->nsub; break;
        case I_FAIL_STATUS: v[i] = m->fail_status; break;
        case I_COUNTER: v[i] = m->s.counter; break;
        case I_TAG_IN: case I_TAG_OUT: v[i] = m->s.tag; break;
        default: return fmi3Error;
        }
    }
    return fmi3OK;
}

fmi3Status fmi3SetInt32(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                        const fmi3Int32 v[], size_t nValues) {
    Model *m = (Model *)c;
    if (nValues != n) return fmi3Error;
    for (size_t i = 0; i < n; i++) {
        switch (vr[i]) {
        case I_METHOD: m->method = v[i]; break;
        case I_NSUB: m->nsub = v[i]; break;
        case I_FAIL_STATUS: m->fail_status = v[i]; break;
        case I_TAG_IN: m->s.tag = v[i]; break;
        default: return fmi3Error;
        }
    }
    return fmi3OK;
}

fmi3Status fmi3GetInt64(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                        fmi3Int64 v[], size_t nValues) {
    Model *m = (Model *)c;
    if (nValues != n) return fmi3Error;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != L_COUNTER) return fmi3Error;
        v[i] = m->s.counter;
    }
    return fmi3OK;
}

fmi3Status fmi3GetBoolean(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                          fmi3Boolean v[], size_t nValues) {
    Model *m = (Model *)c;
    if (nValues != n) return fmi3Error;
    for (size_t i = 0; i < n; i++) {
        switch (vr[i]) {
        case B_FLAG_IN: case B_FLAG_OUT: v[i] = m->s.flag != 0; break;
        case B_POSITIVE: v[i] = m->s.x > 0.0; break;
        default: return fmi3Error;
        }
    }
    return fmi3OK;
}

fmi3Status fmi3SetBoolean(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                          const fmi3Boolean v[], size_t nValues) {
    Model *m = (Model *)c;
    if (nValues != n) return fmi3Error;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != B_FLAG_IN) return fmi3Error;
        m->s.flag = v[i] ? 1 : 0;
    }
    return fmi3OK;
}

fmi3Status fmi3GetString(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                         fmi3String v[], size_t nValues) {
    return n ? fmi3Error : fmi3OK;
}

fmi3Status fmi3SetString(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                         const fmi3String v[], size_t nValues) {
    return n ? fmi3Error : fmi3OK;
}

fmi3Status fmi3GetFMUState(fmi3Instance c, fmi3FMUState *state) {
    if (*state == NULL) *state = malloc(sizeof(State));
    if (*state == NULL) return fmi3Error;
    memcpy(*state, &((Model *)c)->s, sizeof(State));
    return fmi3OK;
}

fmi3Status fmi3SetFMUState(fmi3Instance c, fmi3FMUState state) {
    if (state == NULL) return fmi3Error;
    memcpy(&((Model *)c)->s, state, sizeof(State));
    return fmi3OK;
}

fmi3Status fmi3FreeFMUState(fmi3Instance c, fmi3FMUState *state) {
    free(*state);
    *state = NULL;
    return fmi3OK;
}

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance c, const fmi3ValueReference unknowns[],
                                        size_t nUnknowns, const fmi3ValueReference knowns[],
                                        size_t nKnowns, const fmi3Float64 seed[],
                                        size_t nSeed, fmi3Float64 sensitivity[],
                                        size_t nSensitivity) {
    Model *m = (Model *)c;
    const State *s = &m->s;
    double du = 0.0, df = 0.0;
    if (nSeed != nKnowns || nSensitivity != nUnknowns) return fmi3Error;
    for (size_t k = 0; k < nKnowns; k++) {
        if (knowns[k] == R_U) du += seed[k];
        else if (knowns[k] == R_F) df += seed[k];
        else return fmi3Error;
    }
    /* the step is affine in the inputs: difference of two steps from the stored start */
    double xa = s->x0s, va = s->v0s;
    if (s->h0 > 0.0) {
        double xb = xa, vb = va;
        advance(m, s->h0, s->u, s->f, &xa, &va);
        advance(m, s->h0, s->u + du, s->f + df, &xb, &vb);
        xa = xb - xa;
        va = vb - va;
    } else {
        xa = va = 0.0;
    }
    for (size_t i = 0; i < nUnknowns; i++) {
        switch (unknowns[i]) {
        case R_X: sensitivity[i] = xa; break;
        case R_V: sensitivity[i] = va; break;
        case R_FOUT: sensitivity[i] = m->kc * (xa - du); break;
        default: return fmi3Error;
        }
    }
    return fmi3OK;
}

fmi3Status fmi3DoStep(fmi3Instance c, fmi3Float64 t, fmi3Float64 h, fmi3Boolean noSetPrior,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    Model *m = (Model *)c;
    State *s = &m->s;
    double end = t + h;
    *eventHandlingNeeded = fmi3False;
    *terminateSimulation = fmi3False;
    *earlyReturn = fmi3False;
    *lastSuccessfulTime = t;
    int in_window = m->fail_t >= 0.0 && end > m->fail_t + 1e-12
                    && (m->fail_until < 0.0 || end <= m->fail_until + 1e-12);
    if (in_window && (m->max_step <= 0.0 || h > m->max_step * (1.0 + 1e-12))) {
        char msg[160];
        snprintf(msg, sizeof msg, "injected failure in the step from t = %g over h = %g", t, h);
        log_msg(m, (fmi3Status)m->fail_status, msg);
        return (fmi3Status)m->fail_status;
    }
    if (m->term_t >= 0.0 && end > m->term_t + 1e-12) {
        log_msg(m, fmi3OK, "the model asks to terminate the simulation");
        *terminateSimulation = fmi3True;
        return fmi3OK;
    }
    s->t0 = t; s->x0s = s->x; s->v0s = s->v; s->h0 = h;
    advance(m, h, s->u, s->f, &s->x, &s->v);
    s->t = t + h;
    s->counter += 1;
    *lastSuccessfulTime = s->t;
    return fmi3OK;
}

/* ---------------------------------------------------------------- not supported */
fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
    fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment
    instanceEnvironment, fmi3LogMessageCallback logMessage) { return NULL; }
fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String
    instantiationToken, fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
    fmi3InstanceEnvironment instanceEnvironment, fmi3LogMessageCallback logMessage,
    fmi3ClockUpdateCallback clockUpdate, fmi3LockPreemptionCallback lockPreemption,
    fmi3UnlockPreemptionCallback unlockPreemption) { return NULL; }
fmi3Status fmi3EnterEventMode(fmi3Instance instance) { return fmi3Error; }
fmi3Status fmi3GetFloat32(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t
    nValueReferences, fmi3Float32 values[], size_t nValues) { return fmi3Error; }
fmi3Status fmi3GetInt8(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t
    nValueReferences, fmi3Int8 values[], size_t nValues) { return fmi3Error; }
fmi3Status fmi3GetUInt8(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t
    nValueReferences, fmi3UInt8 values[], size_t nValues) { return fmi3Error; }
fmi3Status fmi3GetInt16(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t
    nValueReferences, fmi3Int16 values[], size_t nValues) { return fmi3Error; }
fmi3Status fmi3GetUInt16(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t
    nValueReferences, fmi3UInt16 values[], size_t nValues) { return fmi3Error; }
fmi3Status fmi3GetUInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t
    nValueReferences, fmi3UInt32 values[], size_t nValues) { return fmi3Error; }
fmi3Status fmi3GetUInt64(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t
    nValueReferences, fmi3UInt64 values[], size_t nValues) { return fmi3Error; }
fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t
    nValueReferences, size_t valueSizes[], fmi3Binary values[], size_t nValues) { return fmi3Error;
    }
fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t
    nValueReferences, fmi3Clock values[]) { return fmi3Error; }
fmi3Status fmi3SetFloat32(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t
    nValueReferences, const fmi3Float32 values[], size_t nValues) { return fmi3Error; }
fmi3Status fmi3SetInt8(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t
    nValueReferences, const fmi3Int8 values[], size_t nValues) { return fmi3Error; }
fmi3Status fmi3SetUInt8(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t
    nValueReferences, const fmi3UInt8 values[], size_t nValues) { return fmi3Error; }
fmi3Status fmi3SetInt16(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t
    nValueReferences, const fmi3Int16 values[], size_t nValues) { return fmi3Error; }
fmi3Status fmi3SetUInt16(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t
    nValueReferences, const fmi3UInt16 values[], size_t nValues) { return fmi3Error; }
fmi3Status fmi3SetUInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t
    nValueReferences, const fmi3UInt32 values[], size_t nValues) { return fmi3Error; }
fmi3Status fmi3SetInt64(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t
    nValueReferences, const fmi3Int64 values[], size_t nValues) { return fmi3Error; }
fmi3Status fmi3SetUInt64(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t
    nValueReferences, const fmi3UInt64 values[], size_t nValues) { return fmi3Error; }
fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t
    nValueReferences, const size_t valueSizes[], const fmi3Binary values[], size_t nValues) { return
    fmi3Error; }
fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t
    nValueReferences, const fmi3Clock values[]) { return fmi3Error; }
fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference
    valueReference, size_t* nDependencies) { return fmi3Error; }
fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent, size_t
    elementIndicesOfDependent[], fmi3ValueReference independents[], size_t
    elementIndicesOfIndependents[], fmi3DependencyKind dependencyKinds[], size_t nDependencies) {
    return fmi3Error; }
fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t* size) {
    return fmi3Error; }
fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState, fmi3Byte
    serializedState[], size_t size) { return fmi3Error; }
fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t
    size, fmi3FMUState* FMUState) { return fmi3Error; }
fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
    size_t nUnknowns, const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
    size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity) { return fmi3Error; }
fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance) { return fmi3Error; }
fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) { return fmi3Error; }
fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
    size_t nValueReferences, fmi3Float64 intervals[], fmi3IntervalQualifier qualifiers[]) { return
    fmi3Error; }
fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference
    valueReferences[], size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[],
    fmi3IntervalQualifier qualifiers[]) { return fmi3Error; }
fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
    size_t nValueReferences, fmi3Float64 shifts[]) { return fmi3Error; }
fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
    size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[]) { return fmi3Error; }
fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
    size_t nValueReferences, const fmi3Float64 intervals[]) { return fmi3Error; }
fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, const fmi3ValueReference
    valueReferences[], size_t nValueReferences, const fmi3UInt64 counters[], const fmi3UInt64
    resolutions[]) { return fmi3Error; }
fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
    size_t nValueReferences, const fmi3Float64 shifts[]) { return fmi3Error; }
fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
    size_t nValueReferences, const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]) { return
    fmi3Error; }
fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance) { return fmi3Error; }
fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean* discreteStatesNeedUpdate,
    fmi3Boolean* terminateSimulation, fmi3Boolean* nominalsOfContinuousStatesChanged, fmi3Boolean*
    valuesOfContinuousStatesChanged, fmi3Boolean* nextEventTimeDefined, fmi3Float64* nextEventTime)
    { return fmi3Error; }
fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) { return fmi3Error; }
fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean
    noSetFMUStatePriorToCurrentPoint, fmi3Boolean* enterEventMode, fmi3Boolean* terminateSimulation)
    { return fmi3Error; }
fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) { return fmi3Error; }
fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[],
    size_t nContinuousStates) { return fmi3Error; }
fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[],
    size_t nContinuousStates) { return fmi3Error; }
fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[], size_t
    nEventIndicators) { return fmi3Error; }
fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[], size_t
    nContinuousStates) { return fmi3Error; }
fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[], size_t
    nContinuousStates) { return fmi3Error; }
fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t* nEventIndicators) { return
    fmi3Error; }
fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t* nContinuousStates) {
    return fmi3Error; }
fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference
    valueReferences[], size_t nValueReferences, const fmi3Int32 orders[], fmi3Float64 values[],
    size_t nValues) { return fmi3Error; }
fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
    fmi3Float64 activationTime) { return fmi3Error; }
