/* A mass on one axis against an end stop, Model Exchange only ("EndStop"):
 * m a = f + F(t) while free, with F(t) = F_step from t_step on (a time event).
 *
 * State event (event indicator s_max - s): when the mass reaches s_max moving towards it,
 * its velocity is reversed and scaled by the coefficient of restitution e (impacts counts
 * them). An impact slower than v_min, or with e = 0, leaves the mass resting at the stop
 * (contact: s = s_max, v = 0, a = 0) until the net force pulls it away again (event
 * indicator f + F(t) while in contact), so the bounces cannot accumulate in finite time.
 */
#include <math.h>

#include "model.h"

const char MODEL_GUID[] = "{70ebe8ec-1d67-42f2-91e4-38dfd627e92f}";

enum { M, S_MAX, E, S_START, V_START, F_STEP, T_STEP, V_MIN, F, S, V, A }; /* Real */
enum { IMPACTS };  /* Integer */
enum { CONTACT };  /* Boolean */
enum { STEPPED };  /* flag: the force step was taken */

const Variable VARIABLES[] = {
    {"m", REAL, M, PARAMETER, 1.0, 1e-12, 1e12, 0},
    {"s_max", REAL, S_MAX, PARAMETER, 0.1, -HUGE_VAL, HUGE_VAL, 0},
    {"e", REAL, E, PARAMETER, 0.5, 0.0, 1.0, 0},
    {"s_start", REAL, S_START, PARAMETER, 0.0, -HUGE_VAL, HUGE_VAL, 0},
    {"v_start", REAL, V_START, PARAMETER, 0.0, -HUGE_VAL, HUGE_VAL, 0},
    {"F_step", REAL, F_STEP, PARAMETER, 2.0, -HUGE_VAL, HUGE_VAL, 0},
    {"t_step", REAL, T_STEP, PARAMETER, 0.5, -HUGE_VAL, HUGE_VAL, 0},
    {"v_min", REAL, V_MIN, PARAMETER, 1e-3, 0.0, HUGE_VAL, 0},
    {"f", REAL, F, INPUT, 0.0, -HUGE_VAL, HUGE_VAL, 0},
    {"s", REAL, S, OUTPUT, 0.0, -HUGE_VAL, HUGE_VAL, 0},
    {"v", REAL, V, OUTPUT, 0.0, -HUGE_VAL, HUGE_VAL, 0},
    {"a", REAL, A, OUTPUT, 0.0, -HUGE_VAL, HUGE_VAL, 0},
    {"impacts", INTEGER, IMPACTS, OUTPUT, 0, -HUGE_VAL, HUGE_VAL, 0},
    {"contact", BOOLEAN, CONTACT, OUTPUT, 0, 0, 1, 0},
};
const int N_VARIABLES = sizeof VARIABLES / sizeof VARIABLES[0];
const int N_STATES = 2;
const int N_EVENT_INDICATORS = 1;

static double force(const ModelData *d) {
    return d->r[F] + (d->flag[STEPPED] ? d->r[F_STEP] : 0.0);
}

static double acceleration(const ModelData *d) {
    return d->b[CONTACT] ? 0.0 : force(d) / d->r[M];
}

const char *model_initialize(ModelData *d) {
    if (d->r[S_START] > d->r[S_MAX]) return "s_start > s_max: the mass would start beyond the stop";
    d->r[S] = d->r[S_START];
    d->r[V] = d->r[V_START];
    d->i[IMPACTS] = 0;
    d->b[CONTACT] = fmi2False;
    d->flag[STEPPED] = d->time >= d->r[T_STEP];
    return NULL;
}

void model_outputs(ModelData *d) { d->r[A] = acceleration(d); }

void model_get_states(const ModelData *d, double x[]) {
    x[0] = d->r[S];
    x[1] = d->r[V];
}

void model_set_states(ModelData *d, const double x[]) {
    d->r[S] = x[0];
    d->r[V] = x[1];
}

void model_derivatives(const ModelData *d, double dx[]) {
    dx[0] = d->b[CONTACT] ? 0.0 : d->r[V];
    dx[1] = acceleration(d);
}

void model_event_indicators(const ModelData *d, double z[]) {
    z[0] = d->b[CONTACT] ? force(d) : d->r[S_MAX] - d->r[S];
}

const char *model_event(ModelData *d, EventResult *result) {
    double *x = d->r;
    if (!d->flag[STEPPED] && d->time >= x[T_STEP]) d->flag[STEPPED] = 1;
    if (!d->b[CONTACT] && x[S] >= x[S_MAX] && x[V] > 0.0) { /* impact */
        d->i[IMPACTS]++;
        x[S] = x[S_MAX];
        x[V] = -x[E] * x[V];
        if (-x[V] <= x[V_MIN]) {
            x[V] = 0.0;
            d->b[CONTACT] = fmi2True;
        }
        result->states_changed = 1;
    } else if (d->b[CONTACT] && force(d) < 0.0) {
        d->b[CONTACT] = fmi2False; /* pulled away from the stop */
    }
    result->next_event_time = d->flag[STEPPED] ? INFINITY : x[T_STEP];
    return NULL;
}
