/* A counter that goes up by one every second and ends the simulation ("Stair"), as the FMI
 * standard's Reference FMU of that name does, with a Real copy that can turn NaN.
 *
 * counter (Integer output) = floor(t / 1 s); y (Real output) = counter, or NaN from t_nan
 * on: a model that diverges without refusing its step, as some tools' FMUs do (built with
 * NON_FINITE_OUTPUTS, fmu.c passes non-finite outputs on). At t_end the FMU ends the
 * simulation (built with MODEL_ENDS): in Co-Simulation the step that reaches t_end stops
 * there and returns fmi2Discard, with fmi2Terminated true and fmi2LastSuccessfulTime t_end
 * (FMI 2.0, 4.2.3); in Model Exchange the time event at t_end sets terminateSimulation.
 * No continuous state; a time event at every whole second (ME).
 */
#include <math.h>

#include "model.h"

const char MODEL_GUID[] = "{6c1f2b0e-3f61-4f0c-9d1e-0b7f3a5e2c48}";

enum { T_END, T_NAN, Y };   /* Real value references */
enum { COUNTER };           /* Integer value references */
#define TICK 1.0            /* s: one count */
#define EPS 1e-9            /* s: a time within this of a tick is on it */

const Variable VARIABLES[] = {
    {"t_end", REAL, T_END, PARAMETER, 9.0, 0.0, 1e300, 0},
    {"t_nan", REAL, T_NAN, PARAMETER, 1e300, 0.0, 1e300, 0},
    {"y", REAL, Y, OUTPUT, 0.0, -HUGE_VAL, HUGE_VAL, 0},
    {"counter", INTEGER, COUNTER, OUTPUT, 0.0, -HUGE_VAL, HUGE_VAL, 0},
};
const int N_VARIABLES = sizeof VARIABLES / sizeof VARIABLES[0];
const int N_STATES = 0;
const int N_EVENT_INDICATORS = 0;

static void count(ModelData *d) { d->i[COUNTER] = (fmi2Integer)floor(d->time / TICK + EPS); }

const char *model_initialize(ModelData *d) {
    count(d);
    return NULL;
}

void model_outputs(ModelData *d) {
    d->r[Y] = d->time >= d->r[T_NAN] ? NAN : (double)d->i[COUNTER];
}

void model_get_states(const ModelData *d, double x[]) { (void)d, (void)x; }
void model_set_states(ModelData *d, const double x[]) { (void)d, (void)x; }
void model_derivatives(const ModelData *d, double dx[]) { (void)d, (void)dx; }
void model_event_indicators(const ModelData *d, double z[]) { (void)d, (void)z; }

const char *model_event(ModelData *d, EventResult *result) {
    count(d);
    result->terminate = d->time >= d->r[T_END] - EPS;
    result->next_event_time = fmin((d->i[COUNTER] + 1) * TICK, d->r[T_END]);
    return NULL;
}

const char *model_step(ModelData *d, double h) {
    double t = d->time;
    d->time = t + h;
    count(d);
    d->time = t;
    return NULL;
}

double model_end_time(const ModelData *d) { return d->r[T_END]; }
