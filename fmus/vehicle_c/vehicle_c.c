/*
 * Vertical-plane railway vehicle as an FMI 2.0 co-simulation FMU (contact interface of
 * docs/interface.md, lateral and longitudinal forces zero).
 *
 * Degrees of freedom q (relative to the ground, from the unloaded spring geometry):
 *   q[0] car-body bounce z_c [m] (up)      q[1] car-body pitch theta_c [rad] (nose up)
 *   q[2] front bogie bounce [m]            q[3] front bogie pitch [rad]
 *   q[4] rear bogie bounce [m]             q[5] rear bogie pitch [rad]
 * A point at longitudinal position x (forward) of a body moves by z + x * theta.
 * Wheelsets follow the rail in rigid contact: wheelset w moves with the mean of the rail
 * inputs uz (and vz, az) of its two wheels. Primary suspension per wheelset (both axle boxes
 * together), secondary suspension per bogie (both sides together).
 *
 * Integration: Newmark average acceleration (beta = 1/4, gamma = 1/2), implicit; the rail
 * inputs set before fmi2DoStep(t, h) are the values at t + h (end-of-step convention).
 * Force of wheel k on the rail, z_T component: Fz = -R_w / 2 with the wheelset reaction
 * R_w = m_w (g + a_up + a_w) - (k1 e_w + c1 de_w/dt), e_w the primary spring extension.
 *
 * The value references are generated with the model description (vehicle_c_vrs.h) by
 * cosim.fmu_build.c_vehicle, the single source of the variable layout.
 *
 * Outputs are never settable (fmi2Set* on one is an fmi2Error that changes nothing); a step
 * of non-finite size or with a non-finite result (a NaN or infinite input) is an fmi2Error
 * that leaves the state as it was. A
 * serialised state carries the build's GUID and is refused by another build; a state taken
 * before initialisation is refused by an initialised instance.
 */

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "vehicle_c_vrs.h"

#define NDOF 6
#define NWS 4
#define NWHEEL 8
#define STATE_MAGIC 0x56434632u /* "VCF2" */
#define GUID_BYTES 64             /* room for MODEL_GUID in a serialised state's header */

/* Serialised state: the magic, this build's GUID (a state of another build, even of the same
 * size, is refused) and the physical state. */
typedef struct {
    unsigned magic;
    char guid[GUID_BYTES];
} StateHeader;

typedef struct {
    fmi2Real r[N_REAL];
    fmi2Integer i[N_INTEGER];
    fmi2Boolean b[N_BOOLEAN];
    double q[NDOF], qd[NDOF], qdd[NDOF];
    double time;
    int initialized;
} PhysicalState;

typedef struct {
    PhysicalState s;
    fmi2CallbackFunctions cb;
    char name[128];
    int logging;
} Instance;

/* Parameter start values of the model description (REAL_DEFAULTS from vehicle_c_vrs.h). */
static void set_default_parameters(PhysicalState *s) {
    static const struct {
        int vr;
        double value;
    } reals[] = REAL_DEFAULTS;
    for (size_t n = 0; n < sizeof reals / sizeof reals[0]; n++) s->r[reals[n].vr] = reals[n].value;
    s->i[VR_TRACK] = TRACK_DEFAULT;
}

static void log_error(Instance *inst, const char *fmt, ...) {
    char msg[512];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    if (inst && inst->cb.logger)
        inst->cb.logger(inst->cb.componentEnvironment, inst->name, fmi2Error, "logStatusError",
                        "%s", msg);
}

/* ---------------------------------------------------------------- model ------------- */

static double par(const PhysicalState *s, int vr) { return s->r[vr]; }

/* Longitudinal position of bogie j (0 front) and wheelset w relative to its bogie [m]. */
static double bogie_x(const PhysicalState *s, int j) {
    return j == 0 ? par(s, VR_BOGIE_SEMI_SPACING) : -par(s, VR_BOGIE_SEMI_SPACING);
}
static double wheelset_dx(const PhysicalState *s, int w) {
    return (w % 2 == 0) ? par(s, VR_SEMI_WHEELBASE) : -par(s, VR_SEMI_WHEELBASE);
}

/* Secondary spring j: extension = d . q ; primary spring w: extension = d . q - z_w. */
static void secondary_d(const PhysicalState *s, int j, double d[NDOF]) {
    memset(d, 0, NDOF * sizeof(double));
    d[0] = 1.0;
    d[1] = bogie_x(s, j);
    d[2 + 2 * j] = -1.0;
}
static void primary_d(const PhysicalState *s, int w, double d[NDOF]) {
    int j = w / 2;
    memset(d, 0, NDOF * sizeof(double));
    d[2 + 2 * j] = 1.0;
    d[3 + 2 * j] = wheelset_dx(s, w);
}

static void add_outer(double A[NDOF][NDOF], const double d[NDOF], double k) {
    for (int a = 0; a < NDOF; a++)
        for (int b = 0; b < NDOF; b++) A[a][b] += k * d[a] * d[b];
}

static void mass_diag(const PhysicalState *s, double m[NDOF]) {
    m[0] = par(s, VR_MASS_BODY);
    m[1] = par(s, VR_INERTIA_BODY);
    m[2] = m[4] = par(s, VR_MASS_BOGIE);
    m[3] = m[5] = par(s, VR_INERTIA_BOGIE);
}

static void assemble(const PhysicalState *s, double K[NDOF][NDOF], double C[NDOF][NDOF]) {
    double d[NDOF];
    memset(K, 0, sizeof(double) * NDOF * NDOF);
    memset(C, 0, sizeof(double) * NDOF * NDOF);
    for (int j = 0; j < 2; j++) {
        secondary_d(s, j, d);
        add_outer(K, d, par(s, VR_K_SECONDARY));
        add_outer(C, d, par(s, VR_C_SECONDARY));
    }
    for (int w = 0; w < NWS; w++) {
        primary_d(s, w, d);
        add_outer(K, d, par(s, VR_K_PRIMARY));
        add_outer(C, d, par(s, VR_C_PRIMARY));
    }
}

/* Wheelset rail motion (mean of its two wheels' inputs) and effective gravity. */
static void wheelset_rail(const PhysicalState *s, int w, double *z, double *v, double *a) {
    int kl = 2 * w + 1, kr = 2 * w + 2;
    *z = 0.5 * (s->r[VR_WHEEL_IN(kl, 1)] + s->r[VR_WHEEL_IN(kr, 1)]);
    *v = 0.5 * (s->r[VR_WHEEL_IN(kl, 3)] + s->r[VR_WHEEL_IN(kr, 3)]);
    *a = 0.5 * (s->r[VR_WHEEL_IN(kl, 5)] + s->r[VR_WHEEL_IN(kr, 5)]);
}
static double gravity_eff(const PhysicalState *s) {
    return par(s, VR_GRAVITY) + s->r[VR_GROUND_A_UP];
}

/* External generalised force with the current (end-of-step) inputs. */
static void load_vector(const PhysicalState *s, double f[NDOF]) {
    double m[NDOF], d[NDOF], z, v, a;
    double g = gravity_eff(s);
    mass_diag(s, m);
    memset(f, 0, NDOF * sizeof(double));
    f[0] = -m[0] * g;
    f[2] = -m[2] * g;
    f[4] = -m[4] * g;
    for (int w = 0; w < NWS; w++) {
        primary_d(s, w, d);
        wheelset_rail(s, w, &z, &v, &a);
        for (int i = 0; i < NDOF; i++)
            f[i] += d[i] * (par(s, VR_K_PRIMARY) * z + par(s, VR_C_PRIMARY) * v);
    }
}

/* Solve A x = b (NDOF x NDOF) by Gaussian elimination with partial pivoting. */
static int solve(double A[NDOF][NDOF], double b[NDOF], double x[NDOF]) {
    double M[NDOF][NDOF + 1];
    for (int i = 0; i < NDOF; i++) {
        for (int j = 0; j < NDOF; j++) M[i][j] = A[i][j];
        M[i][NDOF] = b[i];
    }
    for (int c = 0; c < NDOF; c++) {
        int p = c;
        for (int i = c + 1; i < NDOF; i++)
            if (fabs(M[i][c]) > fabs(M[p][c])) p = i;
        if (fabs(M[p][c]) < 1e-300) return -1;
        if (p != c)
            for (int j = 0; j <= NDOF; j++) {
                double t = M[c][j];
                M[c][j] = M[p][j];
                M[p][j] = t;
            }
        for (int i = c + 1; i < NDOF; i++) {
            double f = M[i][c] / M[c][c];
            for (int j = c; j <= NDOF; j++) M[i][j] -= f * M[c][j];
        }
    }
    for (int i = NDOF - 1; i >= 0; i--) {
        double acc = M[i][NDOF];
        for (int j = i + 1; j < NDOF; j++) acc -= M[i][j] * x[j];
        x[i] = acc / M[i][i];
    }
    return 0;
}

/* Outputs at time t from the state and the current inputs. */
static void update_outputs(PhysicalState *s, double t) {
    double d[NDOF], z, v, a;
    double g = gravity_eff(s);
    double front = par(s, VR_BOGIE_SEMI_SPACING) + par(s, VR_SEMI_WHEELBASE);
    double s_front = par(s, VR_S_FRONT0) * LENGTH_PARAMETER_SCALE - par(s, VR_FRONT_OVERHANG)
                     + par(s, VR_SPEED) * t;
    for (int w = 0; w < NWS; w++) {
        double e = 0.0, ed = 0.0;
        primary_d(s, w, d);
        wheelset_rail(s, w, &z, &v, &a);
        for (int i = 0; i < NDOF; i++) {
            e += d[i] * s->q[i];
            ed += d[i] * s->qd[i];
        }
        e -= z;
        ed -= v;
        double reaction = par(s, VR_MASS_WHEELSET) * (g + a)
                          - (par(s, VR_K_PRIMARY) * e + par(s, VR_C_PRIMARY) * ed);
        double x_w = bogie_x(s, w / 2) + wheelset_dx(s, w);
        double s_w = s_front - (front - x_w);
        for (int side = 0; side < 2; side++) {
            int k = 2 * w + 1 + side;
            s->r[VR_WHEEL_OUT(k, 0)] = s_w;
            s->r[VR_WHEEL_OUT(k, 1)] = par(s, VR_SPEED);
            s->r[VR_WHEEL_OUT(k, 2)] = side == 0 ? par(s, VR_CONTACT_HALF_GAUGE)
                                                 : -par(s, VR_CONTACT_HALF_GAUGE);
            s->r[VR_WHEEL_OUT(k, 3)] = 0.0;
            s->r[VR_WHEEL_OUT(k, 4)] = 0.0;
            s->r[VR_WHEEL_OUT(k, 5)] = -0.5 * reaction * FORCE_OUTPUT_SCALE;
            s->i[VR_WHEEL_TRACK(k)] = s->i[VR_TRACK];
            s->b[VR_WHEEL_ON_BRIDGE(k)] =
                (s_w >= 0.0 && s_w <= par(s, VR_BRIDGE_LENGTH) * LENGTH_PARAMETER_SCALE);
        }
    }
    s->r[VR_BODY_Z] = s->q[0];
    s->r[VR_BODY_AZ] = s->qdd[0];
}

static int static_equilibrium(PhysicalState *s) {
    double K[NDOF][NDOF], C[NDOF][NDOF], f[NDOF];
    assemble(s, K, C);
    load_vector(s, f);
    if (solve(K, f, s->q)) return -1;
    memset(s->qd, 0, sizeof s->qd);
    memset(s->qdd, 0, sizeof s->qdd);
    return 0;
}

static int newmark_step(PhysicalState *s, double h) {
    const double beta = 0.25, gamma = 0.5;
    double K[NDOF][NDOF], C[NDOF][NDOF], f[NDOF], m[NDOF], q1[NDOF];
    double a0 = 1.0 / (beta * h * h), a1 = gamma / (beta * h), a2 = 1.0 / (beta * h);
    double a3 = 1.0 / (2.0 * beta) - 1.0, a4 = gamma / beta - 1.0;
    double a5 = h * (gamma / (2.0 * beta) - 1.0);
    assemble(s, K, C);
    load_vector(s, f);
    mass_diag(s, m);
    double rhs[NDOF];
    for (int i = 0; i < NDOF; i++) {
        rhs[i] = f[i] + m[i] * (a0 * s->q[i] + a2 * s->qd[i] + a3 * s->qdd[i]);
        for (int j = 0; j < NDOF; j++) {
            rhs[i] += C[i][j] * (a1 * s->q[j] + a4 * s->qd[j] + a5 * s->qdd[j]);
            K[i][j] += a1 * C[i][j];
        }
        K[i][i] += a0 * m[i];
    }
    if (solve(K, rhs, q1)) return -1;
    for (int i = 0; i < NDOF; i++) {
        double qdd1 = a0 * (q1[i] - s->q[i]) - a2 * s->qd[i] - a3 * s->qdd[i];
        s->qd[i] += h * ((1.0 - gamma) * s->qdd[i] + gamma * qdd1);
        s->qdd[i] = qdd1;
        s->q[i] = q1[i];
    }
    return 0;
}

/* ---------------------------------------------------------------- FMI ---------------- */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]) {
    (void)n;
    (void)cat;
    ((Instance *)c)->logging = on;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                              fmi2String resources, const fmi2CallbackFunctions *cb,
                              fmi2Boolean visible, fmi2Boolean logging) {
    (void)resources;
    (void)visible;
    if (type != fmi2CoSimulation || !guid || strcmp(guid, MODEL_GUID) != 0) return NULL;
    Instance *inst = (Instance *)calloc(1, sizeof(Instance));
    if (!inst) return NULL;
    if (cb) inst->cb = *cb;
    snprintf(inst->name, sizeof inst->name, "%s", name ? name : "vehicle_c");
    inst->logging = logging;
    set_default_parameters(&inst->s);
    return inst;
}

void fmi2FreeInstance(fmi2Component c) { free(c); }

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDef, fmi2Real tol, fmi2Real t0,
                               fmi2Boolean stopDef, fmi2Real t1) {
    (void)tolDef;
    (void)tol;
    (void)stopDef;
    (void)t1;
    ((Instance *)c)->s.time = t0;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    (void)c;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Instance *inst = (Instance *)c;
    if (static_equilibrium(&inst->s)) {
        log_error(inst, "singular stiffness matrix: check the suspension parameters");
        return fmi2Error;
    }
    inst->s.initialized = 1;
    update_outputs(&inst->s, inst->s.time);
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    (void)c;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    Instance *inst = (Instance *)c;
    memset(&inst->s, 0, sizeof inst->s);
    set_default_parameters(&inst->s);
    return fmi2OK;
}

#define CHECK_VR(vr, n)                                                         \
    if ((vr) >= (n)) {                                                          \
        log_error(inst, "value reference %u out of range", (unsigned)(vr));     \
        return fmi2Error;                                                       \
    }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    Instance *inst = (Instance *)c;
    for (size_t k = 0; k < n; k++) {
        CHECK_VR(vr[k], N_REAL);
        v[k] = inst->s.r[vr[k]];
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          fmi2Integer v[]) {
    Instance *inst = (Instance *)c;
    for (size_t k = 0; k < n; k++) {
        CHECK_VR(vr[k], N_INTEGER);
        v[k] = inst->s.i[vr[k]];
    }
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          fmi2Boolean v[]) {
    Instance *inst = (Instance *)c;
    for (size_t k = 0; k < n; k++) {
        CHECK_VR(vr[k], N_BOOLEAN);
        v[k] = inst->s.b[vr[k]];
    }
    return fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                         fmi2String v[]) {
    (void)vr;
    (void)v;
    Instance *inst = (Instance *)c;
    if (n == 0) return fmi2OK;
    log_error(inst, "the FMU has no String variables");
    return fmi2Error;
}

/* Real variables: parameters (fixed: only before fmi2ExitInitializationMode), inputs,
 * outputs (never settable: docs/interface.md §5). The whole call is checked before any value
 * is written, so a refused call changes nothing. */
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                       const fmi2Real v[]) {
    Instance *inst = (Instance *)c;
    for (size_t k = 0; k < n; k++) {
        CHECK_VR(vr[k], N_REAL);
        if (vr[k] >= VR_FIRST_REAL_OUTPUT) {
            log_error(inst, "Real %u is an output and cannot be set", (unsigned)vr[k]);
            return fmi2Error;
        }
        if (inst->s.initialized && vr[k] < N_REAL_PARAMETERS) {
            log_error(inst, "parameter %u cannot change after initialisation", (unsigned)vr[k]);
            return fmi2Error;
        }
    }
    for (size_t k = 0; k < n; k++) inst->s.r[vr[k]] = v[k];
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Integer v[]) {
    Instance *inst = (Instance *)c;
    for (size_t k = 0; k < n; k++) {
        CHECK_VR(vr[k], N_INTEGER);
        if (vr[k] != VR_TRACK) {
            log_error(inst, "Integer %u is an output and cannot be set", (unsigned)vr[k]);
            return fmi2Error;
        }
        if (inst->s.initialized) {
            log_error(inst, "parameter %u cannot change after initialisation", (unsigned)vr[k]);
            return fmi2Error;
        }
    }
    for (size_t k = 0; k < n; k++) inst->s.i[vr[k]] = v[k];
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Boolean v[]) {
    (void)v;
    Instance *inst = (Instance *)c;
    if (n == 0) return fmi2OK;
    log_error(inst, "Boolean %u is an output and cannot be set", (unsigned)vr[0]);
    return fmi2Error;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                         const fmi2String v[]) {
    return fmi2GetString(c, vr, n, (fmi2String *)v);
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state) {
    Instance *inst = (Instance *)c;
    PhysicalState *copy = (PhysicalState *)(*state ? *state : malloc(sizeof(PhysicalState)));
    if (!copy) return fmi2Error;
    *copy = inst->s;
    *state = copy;
    return fmi2OK;
}

/* A state taken before fmi2ExitInitializationMode is refused by an initialised instance: it
 * holds no equilibrium and would re-open the parameters. */
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) {
    Instance *inst = (Instance *)c;
    if (!state) return fmi2Error;
    if (inst->s.initialized && !((const PhysicalState *)state)->initialized) {
        log_error(inst, "a state taken before initialisation cannot be restored after "
                        "fmi2ExitInitializationMode");
        return fmi2Error;
    }
    inst->s = *(PhysicalState *)state;
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state) {
    (void)c;
    if (state && *state) {
        free(*state);
        *state = NULL;
    }
    return fmi2OK;
}

#define SERIALIZED_SIZE (sizeof(StateHeader) + sizeof(PhysicalState))

static void state_header(StateHeader *h) {
    memset(h, 0, sizeof *h);
    h->magic = STATE_MAGIC;
    snprintf(h->guid, sizeof h->guid, "%s", MODEL_GUID);
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size) {
    (void)c;
    (void)state;
    *size = SERIALIZED_SIZE;
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[],
                                 size_t size) {
    Instance *inst = (Instance *)c;
    StateHeader header;
    if (size < SERIALIZED_SIZE) {
        log_error(inst, "serialisation buffer too small");
        return fmi2Error;
    }
    state_header(&header);
    memcpy(bytes, &header, sizeof header);
    memcpy(bytes + sizeof header, state, sizeof(PhysicalState));
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size,
                                   fmi2FMUstate *state) {
    Instance *inst = (Instance *)c;
    StateHeader header, mine;
    if (size != SERIALIZED_SIZE) {
        log_error(inst, "serialised state of %zu bytes, expected %zu", size, SERIALIZED_SIZE);
        return fmi2Error;
    }
    memcpy(&header, bytes, sizeof header);
    state_header(&mine);
    if (header.magic != STATE_MAGIC) {
        log_error(inst, "not a serialised state of this FMU");
        return fmi2Error;
    }
    if (memcmp(header.guid, mine.guid, sizeof mine.guid) != 0) {
        header.guid[GUID_BYTES - 1] = '\0';
        log_error(inst, "serialised state of another build of this FMU (GUID %s, this FMU %s)",
                  header.guid, MODEL_GUID);
        return fmi2Error;
    }
    PhysicalState *copy = (PhysicalState *)(*state ? *state : malloc(sizeof(PhysicalState)));
    if (!copy) return fmi2Error;
    memcpy(copy, bytes + sizeof header, sizeof(PhysicalState));
    *state = copy;
    return fmi2OK;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz,
                                        const fmi2Real dv[], fmi2Real dz[]) {
    (void)u;
    (void)nu;
    (void)z;
    (void)nz;
    (void)dv;
    (void)dz;
    log_error((Instance *)c, "directional derivatives are not provided");
    return fmi2Error;
}

/* Co-simulation */

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real v[]) {
    (void)vr;
    (void)n;
    (void)order;
    (void)v;
    log_error((Instance *)c, "input derivatives are not supported");
    return fmi2Error;
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t n, const fmi2Integer order[], fmi2Real v[]) {
    return fmi2SetRealInputDerivatives(c, vr, n, order, v);
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior) {
    (void)noSetPrior;
    Instance *inst = (Instance *)c;
    if (!(h > 0.0) || !isfinite(h)) {
        log_error(inst, "communication step size %g must be positive and finite", h);
        return fmi2Error;
    }
    if (fabs(t - inst->s.time) > 1e-9 + 1e-12 * fabs(t)) {
        log_error(inst, "the step starts at t = %.9g s, but this FMU is at t = %.9g s: a "
                  "step starts where the last one ended (or at a restored state's time)",
                  t, inst->s.time);
        return fmi2Error;
    }
    PhysicalState before = inst->s; /* a refused step leaves the state as it was */
    if (newmark_step(&inst->s, h)) {
        inst->s = before;
        log_error(inst, "singular effective stiffness at t = %g s", t);
        return fmi2Error;
    }
    for (int k = 0; k < NDOF; k++) {
        if (!isfinite(inst->s.q[k]) || !isfinite(inst->s.qd[k]) || !isfinite(inst->s.qdd[k])) {
            inst->s = before;
            log_error(inst, "the step to t = %g s gives a non-finite state (a NaN or infinite "
                      "input?); nothing changed", t + h);
            return fmi2Error;
        }
    }
    inst->s.time = t + h;
    update_outputs(&inst->s, t + h);
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    (void)c;
    return fmi2Error;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *v) {
    (void)c;
    (void)s;
    (void)v;
    return fmi2Discard;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *v) {
    if (s == fmi2LastSuccessfulTime) {
        *v = ((Instance *)c)->s.time;
        return fmi2OK;
    }
    return fmi2Discard;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *v) {
    (void)c;
    (void)s;
    (void)v;
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v) {
    (void)c;
    (void)s;
    (void)v;
    return fmi2Discard;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *v) {
    (void)c;
    (void)s;
    (void)v;
    return fmi2Discard;
}

/* Model exchange is not provided: these entry points exist for loaders that resolve every
 * fmi2 symbol, and fail. */

fmi2Status fmi2EnterEventMode(fmi2Component c) { (void)c; return fmi2Error; }
fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *e) {
    (void)c; (void)e; return fmi2Error;
}
fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) { (void)c; return fmi2Error; }
fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean a, fmi2Boolean *b,
                                       fmi2Boolean *d) {
    (void)c; (void)a; (void)b; (void)d; return fmi2Error;
}
fmi2Status fmi2SetTime(fmi2Component c, fmi2Real t) { (void)c; (void)t; return fmi2Error; }
fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t n) {
    (void)c; (void)x; (void)n; return fmi2Error;
}
fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real dx[], size_t n) {
    (void)c; (void)dx; (void)n; return fmi2Error;
}
fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real e[], size_t n) {
    (void)c; (void)e; (void)n; return fmi2Error;
}
fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t n) {
    (void)c; (void)x; (void)n; return fmi2Error;
}
fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x[], size_t n) {
    (void)c; (void)x; (void)n; return fmi2Error;
}
