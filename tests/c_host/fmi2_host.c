/* A minimal FMI 2.0 co-simulation host: load an extracted FMU's binary with dlopen,
 * instantiate, setup, enter/exit initialization, set one Real, doStep N times, read Reals,
 * terminate, free. Written without the FMI headers (the few types are declared here).
 *
 * usage: fmi2_host BINARY MODEL_ID GUID RESOURCE_URI H N VR_IN VALUE VR_OUT... */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Boolean;
typedef int fmi2Status;
typedef void (*Logger)(fmi2ComponentEnvironment, const char *, fmi2Status, const char *,
                       const char *, ...);
typedef struct {
    Logger logger;
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(fmi2ComponentEnvironment, fmi2Status);
    fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

static void logger(fmi2ComponentEnvironment env, const char *name, fmi2Status status,
                   const char *category, const char *message, ...) {
    (void)env;
    va_list ap;
    va_start(ap, message);
    fprintf(stderr, "[%s status %d %s] ", name, status, category ? category : "");
    vfprintf(stderr, message, ap);
    fprintf(stderr, "\n");
    va_end(ap);
}

typedef fmi2Component (*InstantiateFn)(const char *, int, const char *, const char *,
                                       const fmi2CallbackFunctions *, fmi2Boolean, fmi2Boolean);
typedef fmi2Status (*SetupFn)(fmi2Component, fmi2Boolean, fmi2Real, fmi2Real, fmi2Boolean,
                              fmi2Real);
typedef fmi2Status (*ComponentFn)(fmi2Component);
typedef fmi2Status (*RealFn)(fmi2Component, const fmi2ValueReference *, size_t, fmi2Real *);
typedef fmi2Status (*SetRealFn)(fmi2Component, const fmi2ValueReference *, size_t,
                                const fmi2Real *);
typedef fmi2Status (*DoStepFn)(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean);
typedef void (*FreeFn)(fmi2Component);

#define LOAD(var, type, name)                                                  \
    type var = (type)dlsym(lib, name);                                         \
    if (!var) { fprintf(stderr, "missing %s\n", name); return 3; }
#define CHECK(call)                                                            \
    do { int s_ = (call); if (s_ != 0) { fprintf(stderr, "%s -> %d\n", #call, s_); return 4; } } while (0)

int main(int argc, char **argv) {
    if (argc < 10) { fprintf(stderr, "usage: see source\n"); return 1; }
    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) { fprintf(stderr, "dlopen: %s\n", dlerror()); return 2; }
    LOAD(instantiate, InstantiateFn, "fmi2Instantiate");
    LOAD(setup, SetupFn, "fmi2SetupExperiment");
    LOAD(enter, ComponentFn, "fmi2EnterInitializationMode");
    LOAD(exit_, ComponentFn, "fmi2ExitInitializationMode");
    LOAD(set_real, SetRealFn, "fmi2SetReal");
    LOAD(get_real, RealFn, "fmi2GetReal");
    LOAD(do_step, DoStepFn, "fmi2DoStep");
    LOAD(terminate, ComponentFn, "fmi2Terminate");
    LOAD(free_instance, FreeFn, "fmi2FreeInstance");

    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2Component c = instantiate("c_host", 1 /* fmi2CoSimulation */, argv[3], argv[4], &cb,
                                  0, 1);
    if (!c) { fprintf(stderr, "fmi2Instantiate returned NULL\n"); return 5; }
    double h = atof(argv[5]);
    int n = atoi(argv[6]);
    fmi2ValueReference vr_in = (fmi2ValueReference)atoi(argv[7]);
    double value = atof(argv[8]);
    CHECK(setup(c, 0, 0.0, 0.0, 0, 0.0));
    CHECK(enter(c));
    CHECK(exit_(c));
    CHECK(set_real(c, &vr_in, 1, &value));
    double t = 0.0;
    for (int k = 0; k < n; k++) {
        CHECK(do_step(c, t, h, 1));
        t = (k + 1) * h;
    }
    for (int j = 9; j < argc; j++) {
        fmi2ValueReference vr = (fmi2ValueReference)atoi(argv[j]);
        double y;
        CHECK(get_real(c, &vr, 1, &y));
        printf("%u %.17g\n", vr, y);
    }
    CHECK(terminate(c));
    free_instance(c);
    return 0;
}
