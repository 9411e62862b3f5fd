/* A rigid body on one axis in the Modelica flange convention: both torques act on the body,
 * J a = tau + tau_load (Modelica.Mechanics.Rotational.Components.Inertia with its two flange
 * torques; the project's RotatingShaft subtracts its friction input instead, m a = u - F).
 *
 * Built as "Inertia" (angle phi [rad], w [rad/s], a [rad/s2], torques [N.m], J [kg.m2],
 * Integer output revolutions = floor(phi / 2 pi)) or, with -DTRANSLATIONAL, as "Mass"
 * (s [m], v [m/s], a [m/s2], forces f, f_load [N], m [kg], metres = floor(s / 1 m)).
 *
 * locked (Boolean input): the body is held at rest (velocity 0, acceleration 0) while true;
 * held (Boolean output) says the lock is in effect: from the next step in Co-Simulation,
 * from the event in Model Exchange.
 * mode (Integer parameter), Co-Simulation only: 0 integrates exactly for inputs held over
 * the step (constant acceleration, like the project's rigid-body kernel, with the same
 * compensated sums), 1 takes one explicit Euler step per communication step (what a simple
 * fixed-step export does). In Model Exchange the host's solver integrates.
 */
#include <math.h>

#include "model.h"

#ifdef TRANSLATIONAL
#define NAME(rotational, translational) translational
#define PERIOD 1.0 /* m: one count of 'metres' */
const char MODEL_GUID[] = "{22689c83-8aad-4101-ae30-741262e8c820}";
#else
#define NAME(rotational, translational) rotational
#define PERIOD 6.283185307179586 /* rad: one revolution */
const char MODEL_GUID[] = "{3d709992-836b-4920-915d-e30fca0669a9}";
#endif

enum { J, PHI_START, W_START, TAU, TAU_LOAD, PHI, W, A }; /* Real value references */
enum { MODE, TURNS };                                     /* Integer */
enum { LOCKED, HELD };                                    /* Boolean */
enum { X, XC, V, VC }; /* aux: position and velocity as compensated sums (value + carry) */

const Variable VARIABLES[] = {
    {NAME("J", "m"), REAL, J, PARAMETER, 1.0, 1e-12, 1e12, 0},
    {NAME("phi_start", "s_start"), REAL, PHI_START, PARAMETER, 0.0, -HUGE_VAL, HUGE_VAL, 0},
    {NAME("w_start", "v_start"), REAL, W_START, PARAMETER, 0.0, -HUGE_VAL, HUGE_VAL, 0},
    {NAME("tau", "f"), REAL, TAU, INPUT, 0.0, -HUGE_VAL, HUGE_VAL, 0},
    {NAME("tau_load", "f_load"), REAL, TAU_LOAD, INPUT, 0.0, -HUGE_VAL, HUGE_VAL, 0},
    {NAME("phi", "s"), REAL, PHI, OUTPUT, 0.0, -HUGE_VAL, HUGE_VAL, 0},
    {NAME("w", "v"), REAL, W, OUTPUT, 0.0, -HUGE_VAL, HUGE_VAL, 0},
    {"a", REAL, A, OUTPUT, 0.0, -HUGE_VAL, HUGE_VAL, 0},
    {"mode", INTEGER, MODE, PARAMETER, 0, 0, 1, 0},
    {NAME("revolutions", "metres"), INTEGER, TURNS, OUTPUT, 0, -HUGE_VAL, HUGE_VAL, 0},
    {"locked", BOOLEAN, LOCKED, INPUT, 0, 0, 1, 1},
    {"held", BOOLEAN, HELD, OUTPUT, 0, 0, 1, 0},
};
const int N_VARIABLES = sizeof VARIABLES / sizeof VARIABLES[0];
const int N_STATES = 2;
const int N_EVENT_INDICATORS = 2;

/* Compensated (Kahan-Babuska-Neumaier) summation: *sum + *carry holds the total. */
static void add(double *sum, double *carry, double x) {
    double t = *sum + x;
    *carry += fabs(*sum) >= fabs(x) ? (*sum - t) + x : (x - t) + *sum;
    *sum = t;
}

static double acceleration(const ModelData *d) {
    return d->b[LOCKED] ? 0.0 : (d->r[TAU] + d->r[TAU_LOAD]) / d->r[J];
}

static const char *count_periods(ModelData *d) {
    double n = floor((d->aux[X] + d->aux[XC]) / PERIOD);
    if (!(fabs(n) < 2147483647.0))
        return NAME("the angle is beyond the Integer range of 'revolutions'",
                    "the position is beyond the Integer range of 'metres'");
    d->i[TURNS] = (fmi2Integer)n;
    return NULL;
}

const char *model_initialize(ModelData *d) {
    double *s = d->aux;
    s[X] = d->r[PHI_START];
    s[V] = d->b[LOCKED] ? 0.0 : d->r[W_START];
    s[XC] = s[VC] = 0.0;
    d->b[HELD] = d->b[LOCKED];
    return count_periods(d);
}

void model_outputs(ModelData *d) {
    d->r[PHI] = d->aux[X] + d->aux[XC];
    d->r[W] = d->aux[V] + d->aux[VC];
    d->r[A] = acceleration(d);
}

void model_get_states(const ModelData *d, double x[]) {
    x[0] = d->aux[X] + d->aux[XC];
    x[1] = d->aux[V] + d->aux[VC];
}

void model_set_states(ModelData *d, const double x[]) {
    d->aux[X] = x[0];
    d->aux[V] = x[1];
    d->aux[XC] = d->aux[VC] = 0.0;
}

void model_derivatives(const ModelData *d, double dx[]) {
    dx[0] = d->aux[V] + d->aux[VC];
    dx[1] = acceleration(d);
}

/* The count changes when the position leaves [n, n + 1) periods. */
void model_event_indicators(const ModelData *d, double z[]) {
    double q = (d->aux[X] + d->aux[XC]) / PERIOD, n = d->i[TURNS];
    z[0] = (q - n) * PERIOD;
    z[1] = (n + 1.0 - q) * PERIOD;
}

const char *model_event(ModelData *d, EventResult *result) {
    if (d->b[LOCKED] && (d->aux[V] != 0.0 || d->aux[VC] != 0.0)) {
        d->aux[V] = d->aux[VC] = 0.0;
        result->states_changed = 1;
    }
    d->b[HELD] = d->b[LOCKED];
    return count_periods(d);
}

const char *model_step(ModelData *d, double h) {
    double *s = d->aux, a = acceleration(d), v;
    if (d->b[LOCKED]) s[V] = s[VC] = 0.0;
    d->b[HELD] = d->b[LOCKED];
    v = s[V] + s[VC];
    add(&s[X], &s[XC], d->i[MODE] == 0 ? v * h + 0.5 * a * h * h : v * h);
    add(&s[V], &s[VC], a * h);
    return count_periods(d);
}
