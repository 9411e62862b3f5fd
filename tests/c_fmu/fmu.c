/* The FMI 2.0 functions of the C test FMUs, the same for every model (see model.h).
 *
 * Compile with -DFMI_CS and/or -DFMI_ME for the interfaces the FMU offers (an interface not
 * built is refused by fmi2Instantiate and its functions are not exported) and with
 * -DFMI_STATE for fmi2Get/SetFMUstate and serialization (without it they refuse, as
 * canGetAndSetFMUstate="false" in the model description says). Every refusal is logged at
 * error status with the function's name and returns fmi2Error.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "model.h"

typedef enum {
    INSTANTIATED, INITIALIZATION, STEP_COMPLETE, EVENT_MODE, CONTINUOUS_MODE, TERMINATED
} Phase;
static const char *const PHASE[] = {"instantiated", "initialization mode", "step complete",
                                    "event mode", "continuous-time mode", "terminated"};
#define IN(p) (1u << (p))
#define INITIALIZED (IN(STEP_COMPLETE) | IN(EVENT_MODE) | IN(CONTINUOUS_MODE))

typedef struct {
    ModelData d;
    Phase phase;
    fmi2Type type;
    fmi2CallbackFunctions cb;
    fmi2Boolean logging;
    int ended; /* the model ended the simulation (MODEL_ENDS): fmi2Terminated */
    char name[128];
} Instance;

/* Errors are always sent to the logger; other messages only with logging on. The format
 * and its printf arguments go to the logger unformatted, as FMI 2.0 (2.1.5) has it and as
 * many tools' FMUs do: the environment's logger must apply them. */
#define say(c, status, ...)                                                                \
    do {                                                                                   \
        if ((c)->cb.logger != NULL && ((status) != fmi2OK || (c)->logging))                \
            (c)->cb.logger((c)->cb.componentEnvironment, (c)->name, (status),              \
                           (status) == fmi2OK ? "logEvents" : "logStatusError",            \
                           __VA_ARGS__);                                                   \
    } while (0)

static fmi2Status refuse(const Instance *c, const char *function, const char *why) {
    say(c, fmi2Error, "%s: %s", function, why);
    return fmi2Error;
}

static int allowed(const Instance *c, const char *function, unsigned phases) {
    if (phases & IN(c->phase)) return 1;
    say(c, fmi2Error, "%s: not allowed in %s", function, PHASE[c->phase]);
    return 0;
}

static const Variable *lookup(VarType type, fmi2ValueReference vr) {
    for (int k = 0; k < N_VARIABLES; k++)
        if (VARIABLES[k].type == type && VARIABLES[k].vr == vr) return &VARIABLES[k];
    return NULL;
}

static void start_values(Instance *c) {
    memset(&c->d, 0, sizeof c->d);
    c->ended = 0;
    for (int k = 0; k < N_VARIABLES; k++) {
        const Variable *v = &VARIABLES[k];
        if (v->type == REAL) c->d.r[v->vr] = v->start;
        else if (v->type == INTEGER) c->d.i[v->vr] = (fmi2Integer)v->start;
        else c->d.b[v->vr] = v->start != 0.0;
    }
    c->phase = INSTANTIATED;
}

/* Before initialization is done the states follow the parameters; outputs always follow
 * the states and inputs. */
static fmi2Status refresh(Instance *c, const char *function) {
    if (c->phase == INSTANTIATED || c->phase == INITIALIZATION) {
        const char *why = model_initialize(&c->d);
        if (why) return refuse(c, function, why);
    }
    model_outputs(&c->d);
    return fmi2OK;
}

/* --- common functions ------------------------------------------------------------------ */
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t n,
                               const fmi2String categories[]) {
    (void)n, (void)categories;
    ((Instance *)c)->logging = loggingOn;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                              fmi2String resources, const fmi2CallbackFunctions *callbacks,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    Instance *c = calloc(1, sizeof *c);
    (void)resources, (void)visible;
    if (c == NULL) return NULL;
    if (callbacks) c->cb = *callbacks;
    c->logging = loggingOn;
    snprintf(c->name, sizeof c->name, "%s", name ? name : "");
    c->type = type;
#ifndef FMI_CS
    if (type == fmi2CoSimulation) {
        refuse(c, "fmi2Instantiate", "this FMU has no Co-Simulation interface");
        free(c);
        return NULL;
    }
#endif
#ifndef FMI_ME
    if (type == fmi2ModelExchange) {
        refuse(c, "fmi2Instantiate", "this FMU has no Model Exchange interface");
        free(c);
        return NULL;
    }
#endif
#ifdef ONCE_PER_PROCESS
    {
        static int instantiated = 0; /* canBeInstantiatedOnlyOncePerProcess="true" */
        if (instantiated++) {
            say(c, fmi2Error, "fmi2Instantiate: instance %s: this FMU can be instantiated "
                "only once per process (%d times now)", c->name, instantiated);
            free(c);
            return NULL;
        }
    }
#endif
    if (guid == NULL || strcmp(guid, MODEL_GUID) != 0) {
        say(c, fmi2Error, "fmi2Instantiate: GUID %s does not match the model's %s",
            guid ? guid : "(null)", MODEL_GUID);
        free(c);
        return NULL;
    }
    start_values(c);
    return c;
}

void fmi2FreeInstance(fmi2Component c) { free(c); }

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    Instance *m = c;
    (void)toleranceDefined, (void)tolerance, (void)stopTimeDefined, (void)stopTime;
    if (!allowed(m, "fmi2SetupExperiment", IN(INSTANTIATED))) return fmi2Error;
    m->d.time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    Instance *m = c;
    if (!allowed(m, "fmi2EnterInitializationMode", IN(INSTANTIATED))) return fmi2Error;
    m->phase = INITIALIZATION;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Instance *m = c;
    if (!allowed(m, "fmi2ExitInitializationMode", IN(INITIALIZATION))) return fmi2Error;
    if (refresh(m, "fmi2ExitInitializationMode") != fmi2OK) return fmi2Error;
    m->phase = m->type == fmi2ModelExchange ? EVENT_MODE : STEP_COMPLETE;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    Instance *m = c;
    if (!allowed(m, "fmi2Terminate", INITIALIZED)) return fmi2Error;
    m->phase = TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    start_values(c);
    return fmi2OK;
}

/* --- values ---------------------------------------------------------------------------- */
static fmi2Status get_values(Instance *c, const char *function, VarType type,
                             const fmi2ValueReference vr[], size_t n, void *out) {
    if (n == 0) return fmi2OK;
    if (refresh(c, function) != fmi2OK) return fmi2Error;
    for (size_t k = 0; k < n; k++) {
        if (lookup(type, vr[k]) == NULL) {
            say(c, fmi2Error, "%s: no variable of this type has value reference %u", function,
                vr[k]);
            return fmi2Error;
        }
        if (type == REAL) ((fmi2Real *)out)[k] = c->d.r[vr[k]];
        else if (type == INTEGER) ((fmi2Integer *)out)[k] = c->d.i[vr[k]];
        else ((fmi2Boolean *)out)[k] = c->d.b[vr[k]];
    }
    return fmi2OK;
}

static double current(const ModelData *d, const Variable *v) {
    return v->type == REAL ? d->r[v->vr] : v->type == INTEGER ? d->i[v->vr] : d->b[v->vr];
}

static fmi2Status set_values(Instance *c, const char *function, VarType type,
                             const fmi2ValueReference vr[], size_t n, const void *in) {
    if (n > 0 && !allowed(c, function, ~IN(TERMINATED))) return fmi2Error;
    for (size_t k = 0; k < n; k++) {
        const Variable *v = lookup(type, vr[k]);
        double x = type == REAL      ? ((const fmi2Real *)in)[k]
                   : type == INTEGER ? ((const fmi2Integer *)in)[k]
                                     : (((const fmi2Boolean *)in)[k] != fmi2False);
        if (v == NULL) {
            say(c, fmi2Error, "%s: no variable of this type has value reference %u", function,
                vr[k]);
            return fmi2Error;
        }
        if (v->causality == OUTPUT) {
            say(c, fmi2Error, "%s: '%s' is an output", function, v->name);
            return fmi2Error;
        }
        if (v->causality == PARAMETER && c->phase != INSTANTIATED
            && c->phase != INITIALIZATION) {
            say(c, fmi2Error, "%s: parameter '%s' is fixed after initialization", function,
                v->name);
            return fmi2Error;
        }
        /* (setting the value it has is no change: fmpy's CVode re-applies every input) */
        if (v->discrete && c->phase == CONTINUOUS_MODE && x != current(&c->d, v)) {
            say(c, fmi2Error, "%s: discrete input '%s' may change only in event mode",
                function, v->name);
            return fmi2Error;
        }
#ifndef ACCEPT_NON_FINITE
        if (!isfinite(x)) {
            say(c, fmi2Error, "%s: '%s' = %g is not finite", function, v->name, x);
            return fmi2Error;
        }
#endif
        if (x < v->min || x > v->max) {
            say(c, fmi2Error, "%s: '%s' = %.17g is outside its range [%.17g, %.17g]",
                function, v->name, x, v->min, v->max);
            return fmi2Error;
        }
        if (type == REAL) c->d.r[vr[k]] = x;
        else if (type == INTEGER) c->d.i[vr[k]] = (fmi2Integer)x;
        else c->d.b[vr[k]] = (fmi2Boolean)x;
    }
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                       fmi2Real value[]) {
    return get_values(c, "fmi2GetReal", REAL, vr, n, value);
}
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          fmi2Integer value[]) {
    return get_values(c, "fmi2GetInteger", INTEGER, vr, n, value);
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          fmi2Boolean value[]) {
    return get_values(c, "fmi2GetBoolean", BOOLEAN, vr, n, value);
}
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                         fmi2String value[]) {
    (void)vr, (void)value;
    return n == 0 ? fmi2OK : refuse(c, "fmi2GetString", "this FMU has no String variable");
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                       const fmi2Real value[]) {
    return set_values(c, "fmi2SetReal", REAL, vr, n, value);
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Integer value[]) {
    return set_values(c, "fmi2SetInteger", INTEGER, vr, n, value);
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Boolean value[]) {
    return set_values(c, "fmi2SetBoolean", BOOLEAN, vr, n, value);
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                         const fmi2String value[]) {
    (void)vr, (void)value;
    return n == 0 ? fmi2OK : refuse(c, "fmi2SetString", "this FMU has no String variable");
}

/* --- FMU state: a copy of ModelData ---------------------------------------------------- */
#ifdef FMI_STATE
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state) {
    if (*state == NULL) *state = malloc(sizeof(ModelData));
    if (*state == NULL) return refuse(c, "fmi2GetFMUstate", "out of memory");
    memcpy(*state, &((Instance *)c)->d, sizeof(ModelData));
    return fmi2OK;
}
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) {
    if (state == NULL) return refuse(c, "fmi2SetFMUstate", "no FMU state given");
    memcpy(&((Instance *)c)->d, state, sizeof(ModelData));
    return fmi2OK;
}
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state) {
    (void)c;
    free(*state);
    *state = NULL;
    return fmi2OK;
}
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size) {
    (void)c, (void)state;
    *size = sizeof(ModelData);
    return fmi2OK;
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[],
                                 size_t size) {
    if (size != sizeof(ModelData))
        return refuse(c, "fmi2SerializeFMUstate", "wrong size of the byte vector");
    memcpy(bytes, state, size);
    return fmi2OK;
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size,
                                   fmi2FMUstate *state) {
    if (size != sizeof(ModelData))
        return refuse(c, "fmi2DeSerializeFMUstate", "not a serialized state of this FMU");
    if (*state == NULL) *state = malloc(sizeof(ModelData));
    if (*state == NULL) return refuse(c, "fmi2DeSerializeFMUstate", "out of memory");
    memcpy(*state, bytes, size);
    return fmi2OK;
}
#else
#define NO_STATE "canGetAndSetFMUstate is false for this FMU"
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) {
    (void)s;
    return refuse(c, "fmi2GetFMUstate", NO_STATE);
}
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) {
    (void)s;
    return refuse(c, "fmi2SetFMUstate", NO_STATE);
}
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) {
    (void)s;
    return refuse(c, "fmi2FreeFMUstate", NO_STATE);
}
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *size) {
    (void)s, (void)size;
    return refuse(c, "fmi2SerializedFMUstateSize", NO_STATE);
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) {
    (void)s, (void)b, (void)n;
    return refuse(c, "fmi2SerializeFMUstate", NO_STATE);
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n,
                                   fmi2FMUstate *s) {
    (void)s, (void)b, (void)n;
    return refuse(c, "fmi2DeSerializeFMUstate", NO_STATE);
}
#endif

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[],
                                        size_t nu, const fmi2ValueReference z[], size_t nz,
                                        const fmi2Real du[], fmi2Real dz[]) {
    (void)u, (void)nu, (void)z, (void)nz, (void)du, (void)dz;
    return refuse(c, "fmi2GetDirectionalDerivative", "providesDirectionalDerivative is false");
}

/* --- Model Exchange -------------------------------------------------------------------- */
#ifdef FMI_ME
static int sized(const Instance *c, const char *function, size_t n, int expected) {
    if (n == (size_t)expected) return 1;
    say(c, fmi2Error, "%s: %zu values given, the model has %d", function, n, expected);
    return 0;
}

fmi2Status fmi2EnterEventMode(fmi2Component c) {
    Instance *m = c;
    if (!allowed(m, "fmi2EnterEventMode", IN(CONTINUOUS_MODE) | IN(EVENT_MODE)))
        return fmi2Error;
    m->phase = EVENT_MODE;
    return fmi2OK;
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info) {
    Instance *m = c;
    EventResult r = {0, INFINITY, 0};
    const char *why;
    if (!allowed(m, "fmi2NewDiscreteStates", IN(EVENT_MODE))) return fmi2Error;
    why = model_event(&m->d, &r);
    if (why) return refuse(m, "fmi2NewDiscreteStates", why);
    info->newDiscreteStatesNeeded = fmi2False;
    info->terminateSimulation = r.terminate ? fmi2True : fmi2False;
    info->nominalsOfContinuousStatesChanged = fmi2False;
    info->valuesOfContinuousStatesChanged = r.states_changed ? fmi2True : fmi2False;
    info->nextEventTimeDefined = isfinite(r.next_event_time) ? fmi2True : fmi2False;
    info->nextEventTime = isfinite(r.next_event_time) ? r.next_event_time : 0.0;
    if (r.states_changed) say(m, fmi2OK, "event at t = %.17g: states re-initialized", m->d.time);
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) {
    Instance *m = c;
    if (!allowed(m, "fmi2EnterContinuousTimeMode", IN(EVENT_MODE))) return fmi2Error;
    m->phase = CONTINUOUS_MODE;
    return fmi2OK;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode,
                                       fmi2Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!allowed(c, "fmi2CompletedIntegratorStep", IN(CONTINUOUS_MODE))) return fmi2Error;
    *enterEventMode = fmi2False; /* no step events */
    *terminateSimulation = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) {
    Instance *m = c;
    if (!allowed(m, "fmi2SetTime", IN(EVENT_MODE) | IN(CONTINUOUS_MODE))) return fmi2Error;
    m->d.time = time;
    return fmi2OK;
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    Instance *m = c;
    if (!allowed(m, "fmi2SetContinuousStates", IN(CONTINUOUS_MODE))
        || !sized(m, "fmi2SetContinuousStates", nx, N_STATES))
        return fmi2Error;
    for (size_t k = 0; k < nx; k++)
        if (!isfinite(x[k])) return refuse(m, "fmi2SetContinuousStates", "non-finite state");
    model_set_states(&m->d, x);
    return fmi2OK;
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real dx[], size_t nx) {
    Instance *m = c;
    if (!sized(m, "fmi2GetDerivatives", nx, N_STATES)
        || refresh(m, "fmi2GetDerivatives") != fmi2OK)
        return fmi2Error;
    model_derivatives(&m->d, dx);
    return fmi2OK;
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real z[], size_t nz) {
    Instance *m = c;
    if (!sized(m, "fmi2GetEventIndicators", nz, N_EVENT_INDICATORS)
        || refresh(m, "fmi2GetEventIndicators") != fmi2OK)
        return fmi2Error;
    model_event_indicators(&m->d, z);
    return fmi2OK;
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    Instance *m = c;
    if (!sized(m, "fmi2GetContinuousStates", nx, N_STATES)
        || refresh(m, "fmi2GetContinuousStates") != fmi2OK)
        return fmi2Error;
    model_get_states(&m->d, x);
    return fmi2OK;
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    if (!sized(c, "fmi2GetNominalsOfContinuousStates", nx, N_STATES)) return fmi2Error;
    for (size_t k = 0; k < nx; k++) x[k] = 1.0;
    return fmi2OK;
}
#endif

/* --- Co-Simulation --------------------------------------------------------------------- */
#ifdef FMI_CS
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    Instance *m = c;
    const char *why;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!allowed(m, "fmi2DoStep", IN(STEP_COMPLETE))) return fmi2Error;
#ifdef POSITIVE_STEP
    if (!(isfinite(h) && h > 0.0)) {
        say(m, fmi2Error, "fmi2DoStep: Communication step size must be > 0 but was %g.", h);
        return fmi2Error;
    }
#endif
    if (!(isfinite(h) && h >= 0.0)) {
        say(m, fmi2Error, "fmi2DoStep: communication step %.17g s is not a finite time >= 0",
            h);
        return fmi2Error;
    }
    m->d.time = t;
#ifdef MODEL_ENDS
    if (m->ended) return refuse(m, "fmi2DoStep", "the simulation has ended (fmi2Terminated)");
    {
        double end = model_end_time(&m->d);
        if (t + h >= end - 1e-9 * fmax(1.0, fabs(end))) { /* the step stops at the end */
            why = end > t ? model_step(&m->d, end - t) : NULL;
            if (why) return refuse(m, "fmi2DoStep", why);
            m->d.time = fmax(t, end);
            model_outputs(&m->d);
            m->ended = 1;
            say(m, fmi2Discard, "fmi2DoStep: the simulation ends at t = %.17g s", m->d.time);
            return fmi2Discard;
        }
    }
#endif
    why = h > 0.0 ? model_step(&m->d, h) : NULL; /* a step of 0 changes nothing */
    if (why) return refuse(m, "fmi2DoStep", why);
    m->d.time = t + h;
    model_outputs(&m->d);
#ifndef NON_FINITE_OUTPUTS
    for (int k = 0; k < N_VARIABLES; k++) {
        const Variable *v = &VARIABLES[k];
        if (v->type == REAL && v->causality == OUTPUT && !isfinite(m->d.r[v->vr])) {
            say(m, fmi2Error, "fmi2DoStep: output '%s' = %g at t = %.17g s is not finite",
                v->name, m->d.r[v->vr], m->d.time);
            return fmi2Error;
        }
    }
#endif
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    return refuse(c, "fmi2CancelStep", "fmi2DoStep never returns fmi2Pending");
}
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                       size_t n, const fmi2Integer order[],
                                       const fmi2Real value[]) {
    (void)vr, (void)n, (void)order, (void)value;
    return refuse(c, "fmi2SetRealInputDerivatives", "canInterpolateInputs is false");
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t n, const fmi2Integer order[],
                                        fmi2Real value[]) {
    (void)vr, (void)n, (void)order, (void)value;
    return refuse(c, "fmi2GetRealOutputDerivatives", "maxOutputDerivativeOrder is 0");
}
static fmi2Status no_status(fmi2Component c, const char *function) {
    return refuse(c, function, "fmi2DoStep never returns fmi2Pending: no asynchronous status");
}
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *v) {
    (void)s, (void)v;
    return no_status(c, "fmi2GetStatus");
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *v) {
    if (s == fmi2LastSuccessfulTime) { /* where the last step ended */
        *v = ((Instance *)c)->d.time;
        return fmi2OK;
    }
    return no_status(c, "fmi2GetRealStatus");
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *v) {
    (void)s, (void)v;
    return no_status(c, "fmi2GetIntegerStatus");
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v) {
    if (s == fmi2Terminated) { /* the model ended the simulation */
        *v = ((Instance *)c)->ended ? fmi2True : fmi2False;
        return fmi2OK;
    }
    return no_status(c, "fmi2GetBooleanStatus");
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *v) {
    (void)s, (void)v;
    return no_status(c, "fmi2GetStringStatus");
}
#endif
