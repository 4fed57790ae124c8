/* A plain C FMI 2.0 host: no Python in the process. It loads the native WMRController and
   WMRPlant binaries with dlopen, wires them by name as the Python master does (Gauss-Seidel,
   plant first), co-simulates and prints the plant's final pose and the controller's last torques
   (right, left) with 17 digits.

   usage: native_host CONTROLLER_DIR PLANT_DIR STOP STEP [controller|plant NAME=VALUE]...
   where a *_DIR is an extracted FMU; the GUID is read from its modelDescription.xml. */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "host_xml.h"

typedef struct {
    void *library;
    fmi2Component c;
    fmi2InstantiateTYPE *instantiate;
    fmi2FreeInstanceTYPE *free_instance;
    fmi2SetupExperimentTYPE *setup;
    fmi2EnterInitializationModeTYPE *enter;
    fmi2ExitInitializationModeTYPE *exit_init;
    fmi2DoStepTYPE *do_step;
    fmi2SetRealTYPE *set_real;
    fmi2GetRealTYPE *get_real;
    fmi2SetBooleanTYPE *set_boolean;
    fmi2SetIntegerTYPE *set_integer;
    fmi2SetStringTYPE *set_string;
    fmi2TerminateTYPE *terminate;
    char xml[1 << 16];
} Fmu;

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...)
{
    va_list args;
    (void)env;
    va_start(args, message);
    fprintf(stderr, "[%s %d %s] ", name, (int)status, category);
    vfprintf(stderr, message, args);
    fputc('\n', stderr);
    va_end(args);
}

static void *symbol(Fmu *f, const char *name)
{
    return symbol_of(f->library, name);
}

static unsigned reference(Fmu *f, const char *name)
{
    char text[32];
    if (!attribute(f->xml, name, "valueReference", text, sizeof text)) {
        fprintf(stderr, "no variable %s\n", name);
        exit(2);
    }
    return (unsigned)strtoul(text, NULL, 10);
}

static void check(fmi2Status status, const char *what)
{
    if (status != fmi2OK) {
        fprintf(stderr, "%s returned %d\n", what, (int)status);
        exit(3);
    }
}

static void load(Fmu *f, const char *dir, const char *model, fmi2CallbackFunctions *callbacks)
{
    char path[4096], guid[128], uri[4200];
    FILE *file;
    size_t n;
    snprintf(path, sizeof path, "%s/modelDescription.xml", dir);
    if ((file = fopen(path, "rb")) == NULL || (n = fread(f->xml, 1, sizeof f->xml - 1, file)) == 0) {
        fprintf(stderr, "cannot read %s\n", path);
        exit(2);
    }
    fclose(file);
    f->xml[n] = '\0';
    snprintf(path, sizeof path, "%s/binaries/" HOST_FMI2_FOLDER "/%s.so", dir, model);
    if ((f->library = dlopen(path, RTLD_NOW | RTLD_LOCAL)) == NULL) {
        fprintf(stderr, "dlopen %s: %s\n", path, dlerror());
        exit(2);
    }
    f->instantiate = symbol(f, "fmi2Instantiate");
    f->free_instance = symbol(f, "fmi2FreeInstance");
    f->setup = symbol(f, "fmi2SetupExperiment");
    f->enter = symbol(f, "fmi2EnterInitializationMode");
    f->exit_init = symbol(f, "fmi2ExitInitializationMode");
    f->do_step = symbol(f, "fmi2DoStep");
    f->set_real = symbol(f, "fmi2SetReal");
    f->get_real = symbol(f, "fmi2GetReal");
    f->set_boolean = symbol(f, "fmi2SetBoolean");
    f->set_integer = symbol(f, "fmi2SetInteger");
    f->set_string = symbol(f, "fmi2SetString");
    f->terminate = symbol(f, "fmi2Terminate");
    attribute(f->xml, NULL, "guid", guid, sizeof guid);
    snprintf(uri, sizeof uri, "file://%s/resources", dir);
    f->c = f->instantiate(model, fmi2CoSimulation, guid, uri, callbacks, fmi2False, fmi2True);
    if (f->c == NULL) {
        fprintf(stderr, "fmi2Instantiate of %s failed\n", model);
        exit(3);
    }
}

static void set_parameter(Fmu *f, const char *assignment)
{
    char name[256], type[16] = "";
    const char *eq = strchr(assignment, '=');
    fmi2ValueReference vr;
    if (eq == NULL)
        exit(2);
    snprintf(name, sizeof name, "%.*s", (int)(eq - assignment), assignment);
    vr = reference(f, name);
    {   /* the type is the element after the ScalarVariable */
        char key[300];
        const char *p;
        snprintf(key, sizeof key, "name=\"%s\"", name);
        p = strchr(strstr(f->xml, key), '>');
        sscanf(p + 1, " <%15[A-Za-z]", type);
    }
    if (strcmp(type, "Real") == 0) {
        fmi2Real x = strtod(eq + 1, NULL);
        check(f->set_real(f->c, &vr, 1, &x), name);
    } else if (strcmp(type, "Boolean") == 0) {
        fmi2Boolean b = strcmp(eq + 1, "true") == 0;
        check(f->set_boolean(f->c, &vr, 1, &b), name);
    } else if (strcmp(type, "Integer") == 0) {
        fmi2Integer k = (fmi2Integer)strtol(eq + 1, NULL, 10);
        check(f->set_integer(f->c, &vr, 1, &k), name);
    } else {
        fmi2String s = eq + 1;
        check(f->set_string(f->c, &vr, 1, &s), name);
    }
}

static const char *const PLANT_OUT[] = {"pose.x", "pose.y", "pose.theta", "velocity.v", "velocity.w",
                                        "tau_applied.right", "tau_applied.left"};
static const char *const TORQUE[] = {"tau.right", "tau.left"};

int main(int argc, char **argv)
{
    static Fmu ctrl, plant;
    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    fmi2ValueReference from_plant[7], to_ctrl[7], from_ctrl[2], to_plant[2], pose[3];
    fmi2Real y[7], u[2], q[3];
    double stop, h;
    long k, steps;
    int i;
    if (argc < 5)
        return 2;
    load(&ctrl, argv[1], "WMRController", &callbacks);
    load(&plant, argv[2], "WMRPlant", &callbacks);
    stop = strtod(argv[3], NULL);
    h = strtod(argv[4], NULL);
    for (i = 5; i + 1 < argc; i += 2)
        set_parameter(strcmp(argv[i], "plant") == 0 ? &plant : &ctrl, argv[i + 1]);
    for (i = 0; i < 7; i++) {
        from_plant[i] = reference(&plant, PLANT_OUT[i]);
        to_ctrl[i] = reference(&ctrl, PLANT_OUT[i]);
    }
    for (i = 0; i < 2; i++) {
        from_ctrl[i] = reference(&ctrl, TORQUE[i]);
        to_plant[i] = reference(&plant, TORQUE[i]);
    }
    for (i = 0; i < 3; i++)
        pose[i] = from_plant[i];
    check(plant.setup(plant.c, fmi2False, 0.0, 0.0, fmi2False, 0.0), "plant setup");
    check(ctrl.setup(ctrl.c, fmi2False, 0.0, 0.0, fmi2False, 0.0), "controller setup");
    check(plant.enter(plant.c), "plant enter");
    check(ctrl.enter(ctrl.c), "controller enter");
    /* Gauss-Seidel initialisation, plant first, as cosim/master.py */
    check(ctrl.get_real(ctrl.c, from_ctrl, 2, u), "get tau");
    check(plant.set_real(plant.c, to_plant, 2, u), "set tau");
    check(plant.exit_init(plant.c), "plant exit");
    check(plant.get_real(plant.c, from_plant, 7, y), "get plant");
    check(ctrl.set_real(ctrl.c, to_ctrl, 7, y), "set plant");
    check(ctrl.exit_init(ctrl.c), "controller exit");
    steps = (long)(stop / h + 0.5);
    for (k = 0; k < steps; k++) {
        double t = (double)k * h; /* t0 + k h, as the master */
        check(ctrl.get_real(ctrl.c, from_ctrl, 2, u), "get tau");
        check(plant.set_real(plant.c, to_plant, 2, u), "set tau");
        check(plant.do_step(plant.c, t, h, fmi2True), "plant step");
        check(plant.get_real(plant.c, from_plant, 7, y), "get plant");
        check(ctrl.set_real(ctrl.c, to_ctrl, 7, y), "set plant");
        check(ctrl.do_step(ctrl.c, t, h, fmi2True), "controller step");
    }
    check(plant.get_real(plant.c, pose, 3, q), "get pose");
    check(ctrl.get_real(ctrl.c, from_ctrl, 2, u), "get tau");
    printf("%.17g %.17g %.17g %.17g %.17g\n", q[0], q[1], q[2], u[0], u[1]);
    plant.terminate(plant.c);
    ctrl.terminate(ctrl.c);
    plant.free_instance(plant.c);
    ctrl.free_instance(ctrl.c);
    return 0;
}
