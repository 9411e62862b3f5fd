/* The contract between fmu.c (every FMI 2.0 function, the same for each model) and one model
 * (inertia.c, endstop.c).
 *
 * A model keeps its variables in ModelData, indexed by value reference per type, and lists
 * them in VARIABLES (name, type, value reference, causality, start, range): the same facts
 * its hand-written modelDescription.xml states (tests/test_c_fmu.py checks that they agree).
 * fmu.c checks every call against the FMI 2.0 state machine and the variable table, and calls
 * the model functions below. A model function returns NULL, or a message saying why it
 * cannot go on (fmu.c logs it at error status and returns fmi2Error).
 */
#ifndef MODEL_H
#define MODEL_H

#include "fmi2Functions.h"

#define MAX_VR 16 /* value references per type: 0 .. MAX_VR - 1 */

/* Everything an FMU state holds (fmi2GetFMUstate copies it, serialization is its bytes). */
typedef struct {
    fmi2Real time;
    fmi2Real r[MAX_VR];
    fmi2Integer i[MAX_VR];
    fmi2Boolean b[MAX_VR];
    fmi2Real aux[8];    /* the model's own continuous memory (e.g. compensated sums) */
    fmi2Integer flag[4]; /* the model's own discrete memory (e.g. a time event taken) */
} ModelData;

typedef enum { REAL, INTEGER, BOOLEAN } VarType;
typedef enum { PARAMETER, INPUT, OUTPUT } Causality;

typedef struct {
    const char *name;
    VarType type;
    fmi2ValueReference vr;
    Causality causality;
    double start, min, max; /* min/max checked when a parameter is set */
    int discrete;           /* an input that may change only at events (ME) */
} Variable;

/* What an event update reports to fmu.c (ME: fmi2NewDiscreteStates). */
typedef struct {
    int states_changed;     /* continuous states were re-initialized */
    double next_event_time; /* the next time event, or INFINITY */
    int terminate;          /* the model ends the simulation here */
} EventResult;

/* --- defined by the model -------------------------------------------------------------- */
extern const char MODEL_GUID[];
extern const Variable VARIABLES[];
extern const int N_VARIABLES;
extern const int N_STATES;           /* continuous states (ME) */
extern const int N_EVENT_INDICATORS; /* (ME) */

/* Start values are in VARIABLES; this puts the states and discrete variables at their
 * initial values from the parameters (called in initialization mode). */
const char *model_initialize(ModelData *d);
/* Outputs that follow from states and inputs (called before every fmi2Get*). */
void model_outputs(ModelData *d);
/* Model Exchange. */
void model_get_states(const ModelData *d, double x[]);
void model_set_states(ModelData *d, const double x[]);
void model_derivatives(const ModelData *d, double dx[]);
void model_event_indicators(const ModelData *d, double z[]);
const char *model_event(ModelData *d, EventResult *result); /* at d->time, in event mode */
/* Co-Simulation: advance from d->time by h with the inputs held (fmu.c then sets the time). */
const char *model_step(ModelData *d, double h);
#ifdef MODEL_ENDS
/* The time at which the model ends the simulation (fmu.c: fmi2Discard + fmi2Terminated). */
double model_end_time(const ModelData *d);
#endif

#endif
