/* hem: FMI 2.0 FMU (co-simulation and/or model exchange) of the lumped-parameter model of a hydraulic engine mount.
 *
 * Written by hem_cli.export.fmu from this template and the generated model functions (hem_rhs,
 * hem_jacobian, hem_outputs: hem_cli.export.equations). Build on any platform with a C99
 * compiler against the FMI 2.0 headers shipped beside this file, e.g.
 *     cc -shared -fPIC -O2 -I. model.c -o hem_mount.so -lm
 *
 * Inputs: x [m], the mount's displacement (positive in compression), and xdot [m/s], its
 * velocity. Between the times at which they are set, the inputs are extrapolated from the last
 * setting (t_set): xdot(t) = xdot_set + a (t - t_set), x(t) = x_set + xdot_set (t - t_set) +
 * a (t - t_set)^2 / 2, with a the slope of xdot between its last two settings at different
 * times (0 until there are two): inside doStep, and for the outputs read before the next
 * setting (as fmpy's simulate_fmu reads them). So feed both, consistently (xdot = dx/dt): the
 * FMU never differentiates x.
 *
 * doStep integrates z = (V, Qi, Qd, xd) from the communication point over the step by the
 * 2-stage SDIRK method of Alexander (1977), gamma = 1 - 1/sqrt(2): L-stable and stiffly accurate,
 * of order 2, as the stiff contact needs (its time constants are microseconds). Each stage is
 * solved by Newton's method with the analytic Jacobian. The local error is estimated against the
 * embedded first-order solution z_n + h f(Y1), filtered by (I - h gamma J)^-1 (so that stiff,
 * decaying components are not over-estimated), in the norm
 *     sqrt(mean_i (e_i / (rtol (scale_i + max(|z_n,i|, |z_n+1,i|))))^2),
 * scale = (Ap X, Ap X w, Ap X w, gap) with X = 1 mm, w = 2 pi 10 rad/s; a step is accepted when
 * the norm is <= 1, and the next one sized by h (0.9 / norm)^(1/2), within 0.2..4 times.
 * A rubber that is a Maxwell chain adds a state u_j per branch (tau_j du_j/dt = x - u_j), scale X;
 * a chamber wall chain a state w_j per branch after those (tauw_j dw_j/dt = V_w - w_j, V_w =
 * Ap x - V the wall's volume), scale Ap X.
 * Initial state (exitInitializationMode): at rest in static equilibrium at the initial x: no
 * flow, equal chamber pressures, the plate centred, every branch relaxed (u_j = x, w_j = V_w).
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

/*@MODEL@*/

/*@CONSTANTS@*/

#define VR_X 0
#define VR_XDOT 1
#define VR_OUT 2 /* F, P1, P2, Qi, Qd, xd */
#define N_OUT 6
#define VR_PAR (VR_OUT + N_OUT)
#define VR_RTOL (VR_PAR + HEM_NP)
#define VR_STATE (VR_RTOL + 1) /* the states z, then their derivatives (model exchange) */
#define VR_DER (VR_STATE + HEM_NX)
#define N_VR (VR_DER + HEM_NX)

#define SDIRK_GAMMA 0.29289321881345248 /* 1 - 1/sqrt(2) */
#define NEWTON_TOL 1e-3                 /* Newton increment, in units of the error tolerance */
#define NEWTON_MAXIT 10

typedef enum { INSTANTIATED, INITIALISATION, STEPPING, TERMINATED } Phase;

typedef struct {
    double p[HEM_NP];
    double rtol;
    double x, xdot, t_set; /* inputs and the time they were last set at */
    double a, t_xdot;      /* the slope of xdot between its last two settings, the time of the last */
    double z[HEM_NX];
    double t, h;           /* time reached, the step size to try next */
    double scale[HEM_NX];
    long steps, rejected;
    Phase phase;
    fmi2Type type;         /* fmi2ModelExchange or fmi2CoSimulation, as instantiated */
    int logging;
    char *name;
    fmi2CallbackFunctions cb;
} Model;

static void say(Model *m, fmi2Status status, const char *category, const char *fmt, ...)
{
    char text[512];
    va_list ap;
    if (m->cb.logger == NULL || (status == fmi2OK && !m->logging))
        return;
    va_start(ap, fmt);
    vsnprintf(text, sizeof text, fmt, ap);
    va_end(ap);
    m->cb.logger(m->cb.componentEnvironment, m->name, status, category, "%s", text);
}

static double input_x(const Model *m, double t)
{
    double dt = t - m->t_set;
    return m->x + dt * (m->xdot + 0.5 * m->a * dt);
}

static double input_xdot(const Model *m, double t) { return m->xdot + m->a * (t - m->t_set); }

/* In-place LU with partial pivoting of the n x n matrix a (row-major); 0 if singular. */
static int lu_factor(double *a, int *piv, int n)
{
    for (int k = 0; k < n; k++) {
        int r = k;
        for (int i = k + 1; i < n; i++)
            if (fabs(a[i * n + k]) > fabs(a[r * n + k]))
                r = i;
        if (a[r * n + k] == 0.0 || !isfinite(a[r * n + k]))
            return 0;
        piv[k] = r;
        if (r != k)
            for (int j = 0; j < n; j++) {
                double s = a[k * n + j];
                a[k * n + j] = a[r * n + j];
                a[r * n + j] = s;
            }
        for (int i = k + 1; i < n; i++) {
            a[i * n + k] /= a[k * n + k];
            for (int j = k + 1; j < n; j++)
                a[i * n + j] -= a[i * n + k] * a[k * n + j];
        }
    }
    return 1;
}

static void lu_solve(const double *a, const int *piv, int n, double *b)
{
    for (int k = 0; k < n; k++) {
        double s = b[k];
        b[k] = b[piv[k]];
        b[piv[k]] = s;
        for (int i = k + 1; i < n; i++)
            b[i] -= a[i * n + k] * b[k];
    }
    for (int k = n - 1; k >= 0; k--) {
        for (int j = k + 1; j < n; j++)
            b[k] -= a[k * n + j] * b[j];
        b[k] /= a[k * n + k];
    }
}

static double weight(const Model *m, int i, double a, double b)
{
    double big = fabs(a) > fabs(b) ? fabs(a) : fabs(b);
    return 1.0 / (m->rtol * (m->scale[i] + big));
}

/* Newton on Y = B + c f(t, Y) (Y holds the guess). On success the LU of I - c J(Y) is left in
 * lu/piv. Returns 1 when converged. */
static int stage(Model *m, double t, const double *B, double c, double *Y, double *lu, int *piv)
{
    const int n = HEM_NX;
    double f[HEM_NX], r[HEM_NX];
    double x = input_x(m, t);
    for (int it = 0; it < NEWTON_MAXIT; it++) {
        hem_rhs(m->p, x, Y, f);
        hem_jacobian(m->p, x, Y, lu);
        for (int i = 0; i < n * n; i++)
            lu[i] = -c * lu[i];
        for (int i = 0; i < n; i++) {
            lu[i * n + i] += 1.0;
            r[i] = B[i] + c * f[i] - Y[i];
        }
        if (!lu_factor(lu, piv, n))
            return 0;
        lu_solve(lu, piv, n, r);
        if (HEM_XD >= 0) { /* the plate moves at most 0.1 gap per iteration (a contact far off) */
            double limit = 0.1 * m->p[HEM_GAP];
            if (fabs(r[HEM_XD]) > limit) {
                double k = limit / fabs(r[HEM_XD]);
                for (int i = 0; i < n; i++)
                    r[i] *= k;
            }
        }
        double norm = 0.0;
        for (int i = 0; i < n; i++) {
            Y[i] += r[i];
            double e = r[i] * weight(m, i, Y[i], Y[i]);
            norm += e * e;
        }
        if (!isfinite(norm))
            return 0;
        if (sqrt(norm / n) < NEWTON_TOL)
            return 1;
    }
    return 0;
}

/* One SDIRK2 attempt of size h from m->t; returns the error norm (> 1: reject), or -1 when a
 * stage did not converge. Y2 receives the new state. */
static double attempt(Model *m, double h, double *Y2)
{
    const int n = HEM_NX;
    const double g = SDIRK_GAMMA;
    double Y1[HEM_NX], B[HEM_NX], k1[HEM_NX], e[HEM_NX], lu[HEM_NX * HEM_NX];
    int piv[HEM_NX];
    memcpy(Y1, m->z, sizeof Y1);
    if (!stage(m, m->t + g * h, m->z, g * h, Y1, lu, piv))
        return -1.0;
    for (int i = 0; i < n; i++) {
        k1[i] = (Y1[i] - m->z[i]) / (g * h);
        B[i] = m->z[i] + (1.0 - g) * h * k1[i];
        Y2[i] = m->z[i] + h * k1[i]; /* the guess: Euler with the first stage's slope */
    }
    if (!stage(m, m->t + h, B, g * h, Y2, lu, piv))
        return -1.0;
    for (int i = 0; i < n; i++) /* z_n+1 - (z_n + h k1) */
        e[i] = Y2[i] - m->z[i] - h * k1[i];
    lu_solve(lu, piv, n, e);
    double norm = 0.0;
    for (int i = 0; i < n; i++) {
        double w = e[i] * weight(m, i, m->z[i], Y2[i]);
        norm += w * w;
    }
    norm = sqrt(norm / n);
    return isfinite(norm) ? norm : -1.0;
}

static fmi2Status integrate(Model *m, double t_end)
{
    double Y2[HEM_NX];
    double h = m->h > 0.0 ? m->h : (t_end - m->t) / 8.0;
    while (m->t < t_end) {
        double left = t_end - m->t;
        int last = h >= left * (1.0 - 1e-12);
        double hs = last ? left : h;
        double err = attempt(m, hs, Y2);
        if (err < 0.0) { /* a stage failed: a much smaller step */
            m->rejected++;
            h = 0.25 * hs;
        } else if (err <= 1.0) {
            memcpy(m->z, Y2, sizeof Y2);
            m->t = last ? t_end : m->t + hs;
            m->steps++;
            double grow = err > 0.0 ? 0.9 / sqrt(err) : 4.0;
            grow = grow > 4.0 ? 4.0 : (grow < 0.2 ? 0.2 : grow);
            if (!last || hs >= h)
                h = hs * grow;
        } else {
            m->rejected++;
            double shrink = 0.9 / sqrt(err);
            h = hs * (shrink < 0.2 ? 0.2 : shrink);
        }
        if (h < 1e-14 * (1.0 + fabs(m->t))) {
            say(m, fmi2Error, "logStatusError", "step size underflow at t = %.9g s", m->t);
            return fmi2Error;
        }
    }
    m->h = h;
    return fmi2OK;
}

static void initial_state(Model *m)
{
    const double *p = m->p;
    double Ap = p[HEM_AP], C1 = p[3], C2 = p[4], X = 1e-3, w = 2.0 * 3.14159265358979324 * 10.0;
    for (int i = 0; i < HEM_NX; i++)
        m->z[i] = 0.0;
    m->z[0] = Ap * input_x(m, m->t) * C2 / (C1 + C2); /* P1 = P2 */
    m->scale[0] = Ap * X;
    m->scale[1] = Ap * X * w;
    if (HEM_NFLUID > 2) {
        m->scale[2] = Ap * X * w;
        m->scale[3] = p[HEM_GAP];
    }
    for (int j = 0; j < HEM_NBRANCH; j++) {
        m->z[HEM_NFLUID + j] = input_x(m, m->t);
        m->scale[HEM_NFLUID + j] = X;
    }
    for (int j = 0; j < HEM_NWALL; j++) {
        m->z[HEM_NFLUID + HEM_NBRANCH + j] = Ap * input_x(m, m->t) - m->z[0];
        m->scale[HEM_NFLUID + HEM_NBRANCH + j] = Ap * X;
    }
    m->h = 0.0;
}

static void defaults(Model *m)
{
    memcpy(m->p, HEM_START, sizeof m->p);
    m->rtol = HEM_RTOL;
    m->x = m->xdot = m->t_set = m->t = m->h = m->a = m->t_xdot = 0.0;
    m->steps = m->rejected = 0;
    m->phase = INSTANTIATED;
}

/* ---------------------------------------------------------------- the FMI 2.0 interface */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t n, const fmi2String categories[])
{
    (void)n;
    (void)categories;
    ((Model *)c)->logging = loggingOn;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    (void)fmuResourceLocation;
    (void)visible;
    int supported = (fmuType == fmi2CoSimulation && HEM_CS) || (fmuType == fmi2ModelExchange && HEM_ME);
    if (!supported || fmuGUID == NULL || strcmp(fmuGUID, HEM_GUID) != 0) {
        if (functions != NULL && functions->logger != NULL)
            functions->logger(functions->componentEnvironment, instanceName, fmi2Error, "logStatusError",
                              !supported ? (HEM_ME ? "this FMU is for model exchange only"
                                                   : "this FMU is for co-simulation only") : "wrong GUID");
        return NULL;
    }
    Model *m = calloc(1, sizeof(Model));
    if (m == NULL)
        return NULL;
    m->name = malloc(strlen(instanceName ? instanceName : "hem") + 1);
    if (m->name == NULL) {
        free(m);
        return NULL;
    }
    strcpy(m->name, instanceName ? instanceName : "hem");
    if (functions != NULL)
        m->cb = *functions;
    m->type = fmuType;
    m->logging = loggingOn;
    defaults(m);
    return m;
}

void fmi2FreeInstance(fmi2Component c)
{
    Model *m = (Model *)c;
    if (m == NULL)
        return;
    free(m->name);
    free(m);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    Model *m = (Model *)c;
    (void)stopTimeDefined;
    (void)stopTime;
    if (toleranceDefined && tolerance > 0.0)
        m->rtol = tolerance;
    m->t = m->t_set = m->t_xdot = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    ((Model *)c)->phase = INITIALISATION;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    Model *m = (Model *)c;
    if (!(m->rtol > 0.0 && m->rtol < 0.1)) {
        say(m, fmi2Error, "logStatusError", "rtol = %g must be in (0, 0.1)", m->rtol);
        return fmi2Error;
    }
    /* what the equations divide by (C1, C2, Ii; Id, Ad, gap) must be positive, the stop's E too */
    int positive[] = {3, 4, 5, HEM_NFLUID > 2 ? 8 : 3, HEM_NFLUID > 2 ? 11 : 3, HEM_NFLUID > 2 ? 12 : 3, HEM_STOP ? 13 : 3};
    for (size_t i = 0; i < sizeof positive / sizeof positive[0]; i++)
        if (!(m->p[positive[i]] > 0.0) || !isfinite(m->p[positive[i]])) {
            say(m, fmi2Error, "logStatusError", "parameter %d (value reference %d) = %g must be positive",
                positive[i], VR_PAR + positive[i], m->p[positive[i]]);
            return fmi2Error;
        }
    for (int j = 0; j < HEM_NBRANCH; j++) /* the chain's relaxation times */
        if (!(m->p[HEM_TAU + j] > 0.0) || !isfinite(m->p[HEM_TAU + j])) {
            say(m, fmi2Error, "logStatusError", "tau%d = %g must be positive", j + 1, m->p[HEM_TAU + j]);
            return fmi2Error;
        }
    for (int j = 0; j < HEM_NWALL; j++) /* the wall chain's relaxation times */
        if (!(m->p[HEM_TAUW + j] > 0.0) || !isfinite(m->p[HEM_TAUW + j])) {
            say(m, fmi2Error, "logStatusError", "tauw%d = %g must be positive", j + 1, m->p[HEM_TAUW + j]);
            return fmi2Error;
        }
    initial_state(m);
    m->phase = STEPPING;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    ((Model *)c)->phase = TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c)
{
    defaults((Model *)c);
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    Model *m = (Model *)c;
    double y[N_OUT], dz[HEM_NX];
    const double *z = m->z;
    Model start;
    if (m->phase != STEPPING && m->phase != TERMINATED) { /* the initial state it will start from */
        start = *m;
        initial_state(&start);
        z = start.z;
    }
    hem_outputs(m->p, input_x(m, m->t), input_xdot(m, m->t), z, y);
    hem_rhs(m->p, input_x(m, m->t), z, dz);
    for (size_t i = 0; i < nvr; i++) {
        fmi2ValueReference r = vr[i];
        if (r == VR_X)
            value[i] = m->x;
        else if (r == VR_XDOT)
            value[i] = m->xdot;
        else if (r >= VR_OUT && r < VR_OUT + N_OUT)
            value[i] = y[r - VR_OUT];
        else if (r >= VR_PAR && r < VR_PAR + HEM_NP)
            value[i] = m->p[r - VR_PAR];
        else if (r == VR_RTOL)
            value[i] = m->rtol;
        else if (r >= VR_STATE && r < VR_STATE + HEM_NX)
            value[i] = z[r - VR_STATE];
        else if (r >= VR_DER && r < VR_DER + HEM_NX)
            value[i] = dz[r - VR_DER];
        else {
            say(m, fmi2Error, "logStatusError", "no Real variable with value reference %u", (unsigned)r);
            return fmi2Error;
        }
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[])
{
    Model *m = (Model *)c;
    for (size_t i = 0; i < nvr; i++) {
        fmi2ValueReference r = vr[i];
        if (r == VR_X || r == VR_XDOT) {
            if (r == VR_X)
                m->x = value[i];
            else {
                if (m->phase == STEPPING && m->t > m->t_xdot)
                    m->a = (value[i] - m->xdot) / (m->t - m->t_xdot);
                m->xdot = value[i];
                m->t_xdot = m->t;
            }
            m->t_set = m->t;
        } else if ((r >= VR_PAR && r < VR_PAR + HEM_NP) || r == VR_RTOL) {
            if (m->phase == STEPPING || m->phase == TERMINATED) {
                say(m, fmi2Error, "logStatusError", "parameters are fixed after initialisation");
                return fmi2Error;
            }
            if (r == VR_RTOL)
                m->rtol = value[i];
            else
                m->p[r - VR_PAR] = value[i];
        } else {
            say(m, fmi2Error, "logStatusError", "value reference %u cannot be set", (unsigned)r);
            return fmi2Error;
        }
    }
    return fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    Model *m = (Model *)c;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (m->type != fmi2CoSimulation) {
        say(m, fmi2Error, "logStatusError", "doStep of an instance for model exchange");
        return fmi2Error;
    }
    if (m->phase != STEPPING) {
        say(m, fmi2Error, "logStatusError", "doStep before initialisation");
        return fmi2Error;
    }
    if (!(communicationStepSize > 0.0)) {
        say(m, fmi2Error, "logStatusError", "communication step %g must be positive", communicationStepSize);
        return fmi2Error;
    }
    if (fabs(currentCommunicationPoint - m->t) > 1e-9 * (1.0 + fabs(m->t))) {
        say(m, fmi2Error, "logStatusError", "communication point %.12g s is not the time reached, %.12g s",
            currentCommunicationPoint, m->t);
        return fmi2Error;
    }
    m->t = currentCommunicationPoint;
    return integrate(m, currentCommunicationPoint + communicationStepSize);
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    if (s != fmi2LastSuccessfulTime)
        return fmi2Discard;
    *value = ((Model *)c)->t;
    return fmi2OK;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    (void)c;
    (void)s;
    *value = fmi2OK;
    return fmi2Discard;
}

/* ---------------------------------------------------------------- model exchange */

/* Model exchange (when the model description declares it, HEM_ME): the importer's solver
 * integrates the same state z, its continuous states (fmi2GetContinuousStates,
 * fmi2SetContinuousStates; nominals: the scale of the comment at the top), with fmi2GetDerivatives = hem_rhs at the
 * time of fmi2SetTime. The right-hand side is continuous in z and t for every contact law (the
 * stop's force is smoothed, the spring's and the resistance's are powers of |xd|, |Qi| Qi and
 * |Qd| Qd are C1), so there are no event indicators and no events: the solver's own step control
 * resolves the stiff contact. (The output F switches form where |xd| crosses gap: while the plate
 * is free it carries the plate's inertia Ad Id dQd/dt. No state changes there; an indicator
 * |xd| - gap made fmpy's CVode restart about 13 times a cycle, at the plate's bounces on its
 * cage, for no change in K*.) The inputs are extrapolated from their last setting as at the top (a
 * setting counts at the time of the fmi2SetTime before it), so an importer that sets them after
 * fmi2SetTime at every evaluation, as the standard's example loop does, gets exactly its own
 * values, and one that holds them over an output interval (fmpy's simulate_fmu) their
 * second-order extrapolation rather than a lag of half an interval.
 */

static int me_ready(Model *m, size_t n, const char *what)
{
    if (m->type != fmi2ModelExchange) {
        say(m, fmi2Error, "logStatusError", "%s of an instance for co-simulation", what);
        return 0;
    }
    if (n != HEM_NX) {
        say(m, fmi2Error, "logStatusError", "%s: %u values, the model has %d states", what, (unsigned)n, HEM_NX);
        return 0;
    }
    return 1;
}

fmi2Status fmi2EnterEventMode(fmi2Component c) { (void)c; return fmi2OK; }

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info)
{
    (void)c;
    info->newDiscreteStatesNeeded = fmi2False;
    info->terminateSimulation = fmi2False;
    info->nominalsOfContinuousStatesChanged = fmi2False;
    info->valuesOfContinuousStatesChanged = fmi2False;
    info->nextEventTimeDefined = fmi2False;
    info->nextEventTime = 0.0;
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) { (void)c; return fmi2OK; }

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation)
{
    (void)c;
    (void)noSetFMUStatePriorToCurrentPoint;
    *enterEventMode = fmi2False;
    *terminateSimulation = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time)
{
    ((Model *)c)->t = time;
    return fmi2OK;
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx)
{
    Model *m = (Model *)c;
    if (!me_ready(m, nx, "setContinuousStates"))
        return fmi2Error;
    memcpy(m->z, x, sizeof m->z);
    return fmi2OK;
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx)
{
    Model *m = (Model *)c;
    if (!me_ready(m, nx, "getContinuousStates"))
        return fmi2Error;
    memcpy(x, m->z, sizeof m->z);
    return fmi2OK;
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx)
{
    Model *m = (Model *)c;
    if (!me_ready(m, nx, "getDerivatives"))
        return fmi2Error;
    hem_rhs(m->p, input_x(m, m->t), m->z, derivatives);
    for (int i = 0; i < HEM_NX; i++)
        if (!isfinite(derivatives[i])) {
            say(m, fmi2Error, "logStatusError", "the derivative of state %d is not finite at t = %.9g s", i, m->t);
            return fmi2Error;
        }
    return fmi2OK;
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni)
{
    (void)eventIndicators;
    if (ni == 0)
        return fmi2OK;
    say((Model *)c, fmi2Error, "logStatusError", "the model has no event indicators");
    return fmi2Error;
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx)
{
    Model *m = (Model *)c;
    Model start = *m;
    if (!me_ready(m, nx, "getNominalsOfContinuousStates"))
        return fmi2Error;
    initial_state(&start); /* the scale of the states (it depends on the parameters only) */
    memcpy(x_nominal, start.scale, sizeof start.scale);
    return fmi2OK;
}

/* Not supported (the model description says so): return an error. */
#define UNSUPPORTED(m, what) do { say((Model *)(m), fmi2Error, "logStatusError", what " is not supported"); return fmi2Error; } while (0)

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[])
{ (void)vr; (void)value; if (nvr == 0) return fmi2OK; UNSUPPORTED(c, "Integer variables"); }
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[])
{ (void)vr; (void)value; if (nvr == 0) return fmi2OK; UNSUPPORTED(c, "Boolean variables"); }
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[])
{ (void)vr; (void)value; if (nvr == 0) return fmi2OK; UNSUPPORTED(c, "String variables"); }
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[])
{ (void)vr; (void)value; if (nvr == 0) return fmi2OK; UNSUPPORTED(c, "Integer variables"); }
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[])
{ (void)vr; (void)value; if (nvr == 0) return fmi2OK; UNSUPPORTED(c, "Boolean variables"); }
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[])
{ (void)vr; (void)value; if (nvr == 0) return fmi2OK; UNSUPPORTED(c, "String variables"); }
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)s; UNSUPPORTED(c, "getFMUstate"); }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { (void)s; UNSUPPORTED(c, "setFMUstate"); }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)s; UNSUPPORTED(c, "freeFMUstate"); }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n)
{ (void)s; (void)n; UNSUPPORTED(c, "serializedFMUstateSize"); }
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n)
{ (void)s; (void)b; (void)n; UNSUPPORTED(c, "serializeFMUstate"); }
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s)
{ (void)s; (void)b; (void)n; UNSUPPORTED(c, "deSerializeFMUstate"); }
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz, const fmi2Real dv[], fmi2Real dz[])
{ (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)dz; UNSUPPORTED(c, "getDirectionalDerivative"); }
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[])
{ (void)vr; (void)nvr; (void)order; (void)value; UNSUPPORTED(c, "setRealInputDerivatives"); }
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[])
{ (void)vr; (void)nvr; (void)order; (void)value; UNSUPPORTED(c, "getRealOutputDerivatives"); }
fmi2Status fmi2CancelStep(fmi2Component c) { UNSUPPORTED(c, "cancelStep"); }
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *v)
{ (void)c; (void)s; (void)v; return fmi2Discard; }
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v)
{ (void)c; (void)s; (void)v; return fmi2Discard; }
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *v)
{ (void)c; (void)s; (void)v; return fmi2Discard; }
