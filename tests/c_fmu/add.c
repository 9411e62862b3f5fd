/* A pure direct feedthrough, Modelica.Blocks.Math.Add: y = k1 u1 + k2 u2 ("Add").
 *
 * No state: every output follows its inputs within the communication point, so a chain of
 * these is the cheapest Co-Simulation an FMU can offer (the master's own cost per call is
 * what a chain of them measures: bench/bench_master.py). Co-Simulation only.
 */
#include <math.h>

#include "model.h"

const char MODEL_GUID[] = "{d3a0f9f1-26dd-4cc6-a65a-14281b7480fe}";

enum { K1, K2, U1, U2, Y }; /* Real value references */

const Variable VARIABLES[] = {
    {"k1", REAL, K1, PARAMETER, 1.0, -1e12, 1e12, 0},
    {"k2", REAL, K2, PARAMETER, 1.0, -1e12, 1e12, 0},
    {"u1", REAL, U1, INPUT, 0.0, -HUGE_VAL, HUGE_VAL, 0},
    {"u2", REAL, U2, INPUT, 0.0, -HUGE_VAL, HUGE_VAL, 0},
    {"y", REAL, Y, OUTPUT, 0.0, -HUGE_VAL, HUGE_VAL, 0},
};
const int N_VARIABLES = sizeof VARIABLES / sizeof VARIABLES[0];
const int N_STATES = 0;
const int N_EVENT_INDICATORS = 0;

const char *model_initialize(ModelData *d) {
    (void)d;
    return NULL;
}

void model_outputs(ModelData *d) { d->r[Y] = d->r[K1] * d->r[U1] + d->r[K2] * d->r[U2]; }

const char *model_step(ModelData *d, double h) {
    (void)d, (void)h;
    return NULL;
}
