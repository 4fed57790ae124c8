/* A plain C FMI 3.0 host (the FMI 3.0 twin of native_host.c): no Python in the process. It
   loads the native WMRController and WMRPlant binaries with dlopen, wires them by name as the
   Python master does (Gauss-Seidel, plant first) and co-simulates. With ``me TOLERANCE`` the
   plant is instantiated for Model Exchange and this host integrates it between communication
   points itself (Dormand-Prince 5(4), relative and absolute error per step <= TOLERANCE), with
   the controller's torque held; every communication point is an input event (Event Mode).

   usage: native_host3 CONTROLLER_DIR PLANT_DIR STOP STEP [OPTION]...
   options: controller|plant NAME=VALUE (parameters), me TOLERANCE, csv FILE, every N,
            record NAME (recorded every N steps and at the stop time into FILE, time first)
   It prints the plant's final pose with 17 digits (and, with ``me``, the derivative
   evaluations on stderr). A *_DIR is an extracted FMU; the token is read from its description. */
#include <dlfcn.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"
#include "host_xml.h"

#define N_STATES 7 /* the plant's continuous states: the true pose and speeds, the wheel angles */

typedef struct {
    void *library;
    fmi3Instance c;
    fmi3InstantiateCoSimulationTYPE *instantiate_cs;
    fmi3InstantiateModelExchangeTYPE *instantiate_me;
    fmi3FreeInstanceTYPE *free_instance;
    fmi3EnterInitializationModeTYPE *enter;
    fmi3ExitInitializationModeTYPE *exit_init;
    fmi3DoStepTYPE *do_step;
    fmi3SetFloat64TYPE *set_real;
    fmi3GetFloat64TYPE *get_real;
    fmi3SetBooleanTYPE *set_boolean;
    fmi3GetBooleanTYPE *get_boolean;
    fmi3SetInt32TYPE *set_int32;
    fmi3SetStringTYPE *set_string;
    fmi3TerminateTYPE *terminate;
    fmi3EnterEventModeTYPE *enter_event;
    fmi3UpdateDiscreteStatesTYPE *update;
    fmi3EnterContinuousTimeModeTYPE *enter_continuous;
    fmi3SetTimeTYPE *set_time;
    fmi3SetContinuousStatesTYPE *set_states;
    fmi3GetContinuousStatesTYPE *get_states;
    fmi3GetContinuousStateDerivativesTYPE *derivatives;
    char xml[1 << 16];
} Fmu;

static void log_message(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message)
{
    fprintf(stderr, "[%s %d %s] %s\n", (const char *)env, (int)status, category, message);
}

static void *symbol(Fmu *f, const char *name)
{
    return symbol_of(f->library, name);
}

static fmi3ValueReference reference(Fmu *f, const char *name)
{
    char text[32];
    if (!attribute(f->xml, name, "valueReference", text, sizeof text)) {
        fprintf(stderr, "no variable %s\n", name);
        exit(2);
    }
    return (fmi3ValueReference)strtoul(text, NULL, 10);
}

/* Float64, Int32, Boolean, String: the element's tag */
static void type_of(Fmu *f, const char *name, char *type, size_t n)
{
    const char *at = element(f->xml, name);
    if (at == NULL || sscanf(at, "<%15[A-Za-z0-9]", type) != 1)
        snprintf(type, n, "?");
}

static void check(fmi3Status status, const char *what)
{
    if (status != fmi3OK) {
        fprintf(stderr, "%s returned %d\n", what, (int)status);
        exit(3);
    }
}

static void load(Fmu *f, const char *dir, const char *model, int model_exchange)
{
    char path[4096], token[128], resources[4200];
    FILE *file;
    size_t n;
    snprintf(path, sizeof path, "%s/modelDescription.xml", dir);
    if ((file = fopen(path, "rb")) == NULL || (n = fread(f->xml, 1, sizeof f->xml - 1, file)) == 0) {
        fprintf(stderr, "cannot read %s\n", path);
        exit(2);
    }
    fclose(file);
    f->xml[n] = '\0';
    snprintf(path, sizeof path, "%s/binaries/" HOST_FMI3_FOLDER "/%s.so", dir, model);
    if ((f->library = dlopen(path, RTLD_NOW | RTLD_LOCAL)) == NULL) {
        fprintf(stderr, "dlopen %s: %s\n", path, dlerror());
        exit(2);
    }
    f->instantiate_cs = symbol(f, "fmi3InstantiateCoSimulation");
    f->instantiate_me = symbol(f, "fmi3InstantiateModelExchange");
    f->free_instance = symbol(f, "fmi3FreeInstance");
    f->enter = symbol(f, "fmi3EnterInitializationMode");
    f->exit_init = symbol(f, "fmi3ExitInitializationMode");
    f->do_step = symbol(f, "fmi3DoStep");
    f->set_real = symbol(f, "fmi3SetFloat64");
    f->get_real = symbol(f, "fmi3GetFloat64");
    f->set_boolean = symbol(f, "fmi3SetBoolean");
    f->get_boolean = symbol(f, "fmi3GetBoolean");
    f->set_int32 = symbol(f, "fmi3SetInt32");
    f->set_string = symbol(f, "fmi3SetString");
    f->terminate = symbol(f, "fmi3Terminate");
    f->enter_event = symbol(f, "fmi3EnterEventMode");
    f->update = symbol(f, "fmi3UpdateDiscreteStates");
    f->enter_continuous = symbol(f, "fmi3EnterContinuousTimeMode");
    f->set_time = symbol(f, "fmi3SetTime");
    f->set_states = symbol(f, "fmi3SetContinuousStates");
    f->get_states = symbol(f, "fmi3GetContinuousStates");
    f->derivatives = symbol(f, "fmi3GetContinuousStateDerivatives");
    attribute(f->xml, NULL, "instantiationToken", token, sizeof token);
    snprintf(resources, sizeof resources, "%s/resources/", dir);
    f->c = model_exchange
               ? f->instantiate_me(model, token, resources, fmi3False, fmi3True, (void *)model, log_message)
               : f->instantiate_cs(model, token, resources, fmi3False, fmi3True, fmi3False, fmi3False, NULL, 0,
                                   (void *)model, log_message, NULL);
    if (f->c == NULL) {
        fprintf(stderr, "instantiating %s failed\n", model);
        exit(3);
    }
}

static void set_parameter(Fmu *f, const char *assignment)
{
    char name[256], type[16];
    const char *eq = strchr(assignment, '=');
    fmi3ValueReference vr;
    if (eq == NULL)
        exit(2);
    snprintf(name, sizeof name, "%.*s", (int)(eq - assignment), assignment);
    vr = reference(f, name);
    type_of(f, name, type, sizeof type);
    if (strcmp(type, "Float64") == 0) {
        fmi3Float64 x = strtod(eq + 1, NULL);
        check(f->set_real(f->c, &vr, 1, &x, 1), name);
    } else if (strcmp(type, "Boolean") == 0) {
        fmi3Boolean b = strcmp(eq + 1, "true") == 0;
        check(f->set_boolean(f->c, &vr, 1, &b, 1), name);
    } else if (strcmp(type, "Int32") == 0) {
        fmi3Int32 k = (fmi3Int32)strtol(eq + 1, NULL, 10);
        check(f->set_int32(f->c, &vr, 1, &k, 1), name);
    } else {
        fmi3String s = eq + 1;
        check(f->set_string(f->c, &vr, 1, &s, 1), name);
    }
}

/* an input event of the Model Exchange plant: new torques at time t */
static void event(Fmu *plant, const fmi3ValueReference *to_plant, const fmi3Float64 *u)
{
    fmi3Boolean again = fmi3True, terminate, nominals, values, next_defined;
    fmi3Float64 next;
    check(plant->enter_event(plant->c), "plant enter event mode");
    check(plant->set_real(plant->c, to_plant, 2, u, 2), "set tau");
    while (again)
        check(plant->update(plant->c, &again, &terminate, &nominals, &values, &next_defined, &next),
              "plant update discrete states");
    check(plant->enter_continuous(plant->c), "plant enter continuous-time mode");
}

static long evaluations;

static void rhs(Fmu *plant, double t, const double x[N_STATES], double dx[N_STATES])
{
    check(plant->set_time(plant->c, t), "plant set time");
    check(plant->set_states(plant->c, x, N_STATES), "plant set states");
    check(plant->derivatives(plant->c, dx, N_STATES), "plant derivatives");
    evaluations++;
}

/* Dormand-Prince 5(4) from t0 to t1 with error control; x is updated in place */
static void integrate(Fmu *plant, double t0, double t1, double x[N_STATES], double tolerance, double *h)
{
    static const double c[7] = {0.0, 1.0 / 5, 3.0 / 10, 4.0 / 5, 8.0 / 9, 1.0, 1.0};
    static const double a[7][6] = {
        {0}, {1.0 / 5}, {3.0 / 40, 9.0 / 40}, {44.0 / 45, -56.0 / 15, 32.0 / 9},
        {19372.0 / 6561, -25360.0 / 2187, 64448.0 / 6561, -212.0 / 729},
        {9017.0 / 3168, -355.0 / 33, 46732.0 / 5247, 49.0 / 176, -5103.0 / 18656},
        {35.0 / 384, 0.0, 500.0 / 1113, 125.0 / 192, -2187.0 / 6784, 11.0 / 84}};
    static const double e[7] = {71.0 / 57600, 0.0, -71.0 / 16695, 71.0 / 1920, -17253.0 / 339200, 22.0 / 525,
                                -1.0 / 40};
    double t = t0;
    while (t < t1) {
        double k[7][N_STATES], y[N_STATES], error = 0.0, step = *h < t1 - t ? *h : t1 - t;
        int s, j, i;
        for (s = 0; s < 7; s++) {
            for (i = 0; i < N_STATES; i++) {
                y[i] = x[i];
                for (j = 0; j < s; j++)
                    y[i] += step * a[s][j] * k[j][i];
            }
            rhs(plant, t + c[s] * step, y, k[s]);
        }
        for (i = 0; i < N_STATES; i++) {
            double err = 0.0, scale = tolerance * (1.0 + fabs(y[i]));
            for (s = 0; s < 7; s++)
                err += step * e[s] * k[s][i];
            error = fmax(error, fabs(err) / scale);
        }
        if (error <= 1.0) {
            t = step == t1 - t ? t1 : t + step;
            memcpy(x, y, sizeof y); /* the 7th stage is at the new point: y is the 5th-order solution */
        }
        *h = step * fmin(5.0, fmax(0.2, 0.9 * pow(error > 1e-300 ? error : 1e-300, -0.2)));
    }
}

static const char *const PLANT_OUT[] = {"pose.x", "pose.y", "pose.theta", "velocity.v", "velocity.w",
                                        "tau_applied.right", "tau_applied.left"};
static const char *const TORQUE[] = {"tau.right", "tau.left"};

typedef struct {
    Fmu *fmu;
    fmi3ValueReference vr;
    int boolean;
} Recorded;

static void record(FILE *csv, double t, const Recorded *r, int n)
{
    int i;
    if (csv == NULL)
        return;
    fprintf(csv, "%.17g", t);
    for (i = 0; i < n; i++) {
        if (r[i].boolean) {
            fmi3Boolean b;
            check(r[i].fmu->get_boolean(r[i].fmu->c, &r[i].vr, 1, &b, 1), "record");
            fprintf(csv, ",%d", b ? 1 : 0);
        } else {
            fmi3Float64 x;
            check(r[i].fmu->get_real(r[i].fmu->c, &r[i].vr, 1, &x, 1), "record");
            fprintf(csv, ",%.17g", x);
        }
    }
    fputc('\n', csv);
}

int main(int argc, char **argv)
{
    static Fmu ctrl, plant;
    static Recorded recorded[64];
    fmi3ValueReference from_plant[7], to_ctrl[7], from_ctrl[2], to_plant[2], pose[3];
    fmi3Float64 y[7], u[2], q[3], x[N_STATES];
    double stop, h, tolerance = 0.0, substep = 1e-3;
    long k, steps, every = 1;
    int i, n_recorded = 0, model_exchange = 0;
    const char *csv_path = NULL;
    FILE *csv = NULL;
    char type[16];
    if (argc < 5)
        return 2;
    for (i = 5; i + 1 < argc; i += 2)
        if (strcmp(argv[i], "me") == 0) {
            model_exchange = 1;
            tolerance = strtod(argv[i + 1], NULL);
        }
    load(&ctrl, argv[1], "WMRController", 0);
    load(&plant, argv[2], "WMRPlant", model_exchange);
    stop = strtod(argv[3], NULL);
    h = strtod(argv[4], NULL);
    for (i = 5; i + 1 < argc; i += 2) {
        if (strcmp(argv[i], "plant") == 0 || strcmp(argv[i], "controller") == 0)
            set_parameter(strcmp(argv[i], "plant") == 0 ? &plant : &ctrl, argv[i + 1]);
        else if (strcmp(argv[i], "csv") == 0)
            csv_path = argv[i + 1];
        else if (strcmp(argv[i], "every") == 0)
            every = strtol(argv[i + 1], NULL, 10);
        else if (strcmp(argv[i], "record") == 0 && n_recorded < 64) {
            char causality[16] = "";
            Recorded *r = &recorded[n_recorded++];
            attribute(plant.xml, argv[i + 1], "causality", causality, sizeof causality);
            r->fmu = strcmp(causality, "output") == 0 ? &plant : &ctrl;
            r->vr = reference(r->fmu, argv[i + 1]);
            type_of(r->fmu, argv[i + 1], type, sizeof type);
            r->boolean = strcmp(type, "Boolean") == 0;
        }
    }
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
    if (csv_path != NULL && (csv = fopen(csv_path, "w")) == NULL)
        return 2;
    if (csv != NULL) {
        fprintf(csv, "time");
        for (i = 5; i + 1 < argc; i += 2)
            if (strcmp(argv[i], "record") == 0)
                fprintf(csv, ",%s", argv[i + 1]);
        fputc('\n', csv);
    }
    check(plant.enter(plant.c, fmi3False, 0.0, 0.0, fmi3True, stop), "plant enter");
    check(ctrl.enter(ctrl.c, fmi3False, 0.0, 0.0, fmi3True, stop), "controller enter");
    /* Gauss-Seidel initialisation, plant first, as cosim/engine/master.py */
    check(ctrl.get_real(ctrl.c, from_ctrl, 2, u, 2), "get tau");
    check(plant.set_real(plant.c, to_plant, 2, u, 2), "set tau");
    check(plant.exit_init(plant.c), "plant exit");
    if (model_exchange) {
        fmi3Boolean again = fmi3True, terminate, nominals, values, next_defined;
        fmi3Float64 next;
        while (again)
            check(plant.update(plant.c, &again, &terminate, &nominals, &values, &next_defined, &next), "update");
        check(plant.enter_continuous(plant.c), "plant enter continuous-time mode");
        check(plant.get_states(plant.c, x, N_STATES), "plant states");
    }
    check(plant.get_real(plant.c, from_plant, 7, y, 7), "get plant");
    check(ctrl.set_real(ctrl.c, to_ctrl, 7, y, 7), "set plant");
    check(ctrl.exit_init(ctrl.c), "controller exit");
    steps = (long)(stop / h + 0.5);
    for (k = 0; k < steps; k++) {
        double t = (double)k * h; /* t0 + k h, as the master */
        fmi3Boolean event_needed, terminate, early;
        fmi3Float64 reached;
        if (k % every == 0)
            record(csv, t, recorded, n_recorded);
        check(ctrl.get_real(ctrl.c, from_ctrl, 2, u, 2), "get tau");
        if (model_exchange) {
            event(&plant, to_plant, u);
            integrate(&plant, t, t + h, x, tolerance, &substep);
            check(plant.set_time(plant.c, t + h), "plant set time");
            check(plant.set_states(plant.c, x, N_STATES), "plant set states");
        } else {
            check(plant.set_real(plant.c, to_plant, 2, u, 2), "set tau");
            check(plant.do_step(plant.c, t, h, fmi3True, &event_needed, &terminate, &early, &reached), "plant step");
        }
        check(plant.get_real(plant.c, from_plant, 7, y, 7), "get plant");
        check(ctrl.set_real(ctrl.c, to_ctrl, 7, y, 7), "set plant");
        check(ctrl.do_step(ctrl.c, t, h, fmi3True, &event_needed, &terminate, &early, &reached), "controller step");
    }
    record(csv, (double)steps * h, recorded, n_recorded);
    if (csv != NULL)
        fclose(csv);
    check(plant.get_real(plant.c, pose, 3, q, 3), "get pose");
    printf("%.17g %.17g %.17g\n", q[0], q[1], q[2]);
    if (model_exchange)
        fprintf(stderr, "%ld derivative evaluations\n", evaluations);
    check(plant.terminate(plant.c), "plant terminate");
    check(ctrl.terminate(ctrl.c), "controller terminate");
    plant.free_instance(plant.c);
    ctrl.free_instance(ctrl.c);
    return 0;
}
