/* The stepping kernel of the co-simulation master (cosim/engine/kernel.py drives it).

   The master in Python loads the FMUs with fmpy, checks the wiring, initialises the instances
   and builds the plan: one op per FMI call of a communication step, in the order of the
   algorithm (Gauss-Seidel or Jacobi), each naming its component, its value references and the
   shared array of its connection group. kernel_run executes the plan for the communication
   points k_begin <= k < k_end at t_k = t0 + k h (never a running sum), records the chosen
   variables at the record points into the caller's row buffer, checks every status and every
   Real value read for finiteness, and says where and why it stopped.

   Only the small functions under "FMI shims" know an FMI version: a component carries a
   version tag and the function pointers of its version (FMI 2.0 or 3.0), and each shim has one
   case per version. C99, no globals: everything lives in the caller's structs. */

#include <math.h>
#include <stddef.h>
#include <stdint.h>

#include "fmi2FunctionTypes.h"
#include "fmi3FunctionTypes.h"

enum { KERNEL_FMI2 = 2, KERNEL_FMI3 = 3 };                     /* KernelComponent.version */
enum { TYPE_REAL = 0, TYPE_INTEGER = 1, TYPE_BOOLEAN = 2 };    /* KernelOp.type */
enum { OP_GET = 0, OP_SET = 1, OP_STEP = 2, OP_ADD = 3 };      /* KernelOp.kind */
/* KernelStop.reason */
enum { STOP_CHUNK = 0, STOP_DONE = 1, STOP_STATUS = 2, STOP_NON_FINITE = 3, STOP_RECORD_STATUS = 4,
       STOP_RECORD_NON_FINITE = 5, STOP_BAD_PLAN = 6, STOP_TERMINATION = 7 };

typedef struct {
    fmi2DoStepTYPE *do_step;
    fmi2GetRealTYPE *get_real;
    fmi2SetRealTYPE *set_real;
    fmi2GetIntegerTYPE *get_integer;
    fmi2SetIntegerTYPE *set_integer;
    fmi2GetBooleanTYPE *get_boolean;
    fmi2SetBooleanTYPE *set_boolean;
} Fmi2Calls;

/* in the order of Fmi2Calls: the Python side fills either from the same list of names */
typedef struct {
    fmi3DoStepTYPE *do_step;
    fmi3GetFloat64TYPE *get_float64;
    fmi3SetFloat64TYPE *set_float64;
    fmi3GetInt32TYPE *get_int32;
    fmi3SetInt32TYPE *set_int32;
    fmi3GetBooleanTYPE *get_boolean;
    fmi3SetBooleanTYPE *set_boolean;
} Fmi3Calls;

typedef struct {
    int32_t version;   /* KERNEL_FMI2 or KERNEL_FMI3: which member of calls is valid */
    void *instance;    /* the fmi2Component or fmi3Instance */
    union {
        Fmi2Calls fmi2;
        Fmi3Calls fmi3;
    } calls;
} KernelComponent;

typedef struct {
    int32_t kind;       /* OP_GET, OP_SET, OP_STEP, OP_ADD */
    int32_t component;  /* index into the components */
    int32_t type;       /* TYPE_* of the values (FMI 3.0: Float64, Int32, Boolean) */
    int32_t check;      /* OP_GET: 1 to check the Real values for finiteness */
    size_t n;           /* values (OP_ADD: terms) */
    const fmi2ValueReference *vr;
    void *values;       /* the connection group's shared array */
    const int32_t *index;  /* record op: the row column of each value; OP_ADD: the value each term adds to */
    size_t offset;      /* OP_ADD: first term of this op in a row of the samples */
} KernelOp;

typedef struct {
    double t0, h;
    int64_t steps;               /* communication steps of the run: t_steps is the stop time */
    int64_t every;               /* record every n-th point (and the last) */
    const KernelOp *record;      /* OP_GETs into the row; NULL if nothing is recorded */
    size_t n_record, width;      /* record ops, recorded values per row (a row is time + width) */
    const double *samples;       /* OP_ADD terms, one row of sample_width per point from k_begin */
    size_t sample_width;
} KernelPlan;

typedef struct {
    int64_t k;        /* the point it stopped at: k_end, the stop point, or where it failed */
    int64_t rows;     /* rows written into the buffer */
    int32_t reason;   /* STOP_* */
    int32_t op;       /* the failed op (of the plan, or of the record ops) */
    int32_t status;   /* the failed call's status */
    int32_t column;   /* STOP_NON_FINITE: the value; STOP_RECORD_NON_FINITE: the row column */
} KernelStop;

/* -- FMI shims: the only version-specific code ------------------------------------------------ */

/* *terminate: the FMU asked to end the simulation (FMI 3.0's terminateSimulation; FMI 2.0 has none) */
static int32_t component_step(const KernelComponent *c, double t, double h, int32_t *terminate)
{
    switch (c->version) {
    case KERNEL_FMI2: return (int32_t)c->calls.fmi2.do_step(c->instance, t, h, fmi2True);
    case KERNEL_FMI3: {
        /* the instances are made with earlyReturnAllowed = false and the master handles no events:
           of what fmi3DoStep reports back only terminateSimulation matters */
        fmi3Boolean event_handling_needed, terminate_simulation = fmi3False, early_return;
        fmi3Float64 last_successful_time;
        const int32_t status = (int32_t)c->calls.fmi3.do_step(c->instance, t, h, fmi3True, &event_handling_needed,
                                                              &terminate_simulation, &early_return,
                                                              &last_successful_time);
        *terminate = terminate_simulation ? 1 : 0;
        return status;
    }
    default: return fmi2Fatal;
    }
}

/* the fmi3Status codes 0-4 are those of fmi2Status: the callers compare with fmi2Warning */
static int32_t component_get(const KernelComponent *c, int32_t type, const fmi2ValueReference *vr, size_t n,
                             void *values)
{
    if (c->version == KERNEL_FMI2) {
        const Fmi2Calls *f = &c->calls.fmi2;
        switch (type) {
        case TYPE_REAL: return (int32_t)f->get_real(c->instance, vr, n, (fmi2Real *)values);
        case TYPE_INTEGER: return (int32_t)f->get_integer(c->instance, vr, n, (fmi2Integer *)values);
        case TYPE_BOOLEAN: return (int32_t)f->get_boolean(c->instance, vr, n, (fmi2Boolean *)values);
        default: return fmi2Fatal;
        }
    }
    if (c->version == KERNEL_FMI3) {
        const Fmi3Calls *f = &c->calls.fmi3;
        const fmi3ValueReference *vr3 = (const fmi3ValueReference *)vr;
        switch (type) {  /* scalars only: nValues = nValueReferences */
        case TYPE_REAL: return (int32_t)f->get_float64(c->instance, vr3, n, (fmi3Float64 *)values, n);
        case TYPE_INTEGER: return (int32_t)f->get_int32(c->instance, vr3, n, (fmi3Int32 *)values, n);
        case TYPE_BOOLEAN: return (int32_t)f->get_boolean(c->instance, vr3, n, (fmi3Boolean *)values, n);
        default: return fmi2Fatal;
        }
    }
    return fmi2Fatal;
}

static int32_t component_set(const KernelComponent *c, int32_t type, const fmi2ValueReference *vr, size_t n,
                             const void *values)
{
    if (c->version == KERNEL_FMI2) {
        const Fmi2Calls *f = &c->calls.fmi2;
        switch (type) {
        case TYPE_REAL: return (int32_t)f->set_real(c->instance, vr, n, (const fmi2Real *)values);
        case TYPE_INTEGER: return (int32_t)f->set_integer(c->instance, vr, n, (const fmi2Integer *)values);
        case TYPE_BOOLEAN: return (int32_t)f->set_boolean(c->instance, vr, n, (const fmi2Boolean *)values);
        default: return fmi2Fatal;
        }
    }
    if (c->version == KERNEL_FMI3) {
        const Fmi3Calls *f = &c->calls.fmi3;
        const fmi3ValueReference *vr3 = (const fmi3ValueReference *)vr;
        switch (type) {
        case TYPE_REAL: return (int32_t)f->set_float64(c->instance, vr3, n, (const fmi3Float64 *)values, n);
        case TYPE_INTEGER: return (int32_t)f->set_int32(c->instance, vr3, n, (const fmi3Int32 *)values, n);
        case TYPE_BOOLEAN: return (int32_t)f->set_boolean(c->instance, vr3, n, (const fmi3Boolean *)values, n);
        default: return fmi2Fatal;
        }
    }
    return fmi2Fatal;
}

/* value i of a getter's array as a double: FMI 2.0 Integer and Boolean are both int, FMI 3.0
   Int32 is int32_t and its Boolean a C bool */
static double as_double(const KernelComponent *c, int32_t type, const void *values, size_t i)
{
    if (type == TYPE_REAL) return ((const double *)values)[i];
    if (c->version == KERNEL_FMI3)
        return type == TYPE_BOOLEAN ? (double)((const fmi3Boolean *)values)[i] : (double)((const fmi3Int32 *)values)[i];
    return (double)((const fmi2Integer *)values)[i];
}

/* -- the loop ---------------------------------------------------------------------------------- */

/* the index of the first non-finite of n doubles, or -1 */
static int32_t first_non_finite(const double *x, size_t n)
{
    for (size_t i = 0; i < n; i++)
        if (!isfinite(x[i])) return (int32_t)i;
    return -1;
}

static int32_t stop_at(KernelStop *stop, int64_t k, int32_t reason, size_t op, int32_t status, int32_t column)
{
    stop->k = k;
    stop->reason = reason;
    stop->op = (int32_t)op;
    stop->status = status;
    stop->column = column;
    return reason;
}

/* read the recorded values at t into row (time first); 0, or the STOP_* reason */
static int32_t record_row(const KernelComponent *components, const KernelPlan *plan, double t, double *row,
                          KernelStop *stop, int64_t k)
{
    row[0] = t;
    for (size_t r = 0; r < plan->n_record; r++) {
        const KernelOp *op = &plan->record[r];
        const KernelComponent *c = &components[op->component];
        int32_t status = component_get(c, op->type, op->vr, op->n, op->values);
        if (status > fmi2Warning) return stop_at(stop, k, STOP_RECORD_STATUS, r, status, 0);
        for (size_t i = 0; i < op->n; i++) row[1 + op->index[i]] = as_double(c, op->type, op->values, i);
    }
    int32_t bad = first_non_finite(row + 1, plan->width);
    return bad < 0 ? 0 : stop_at(stop, k, STOP_RECORD_NON_FINITE, 0, 0, bad);
}

/* one communication step from t; 0, or the STOP_* reason */
static int32_t step_all(const KernelComponent *components, const KernelOp *ops, size_t n_ops,
                        const double *samples, double t, double h, KernelStop *stop, int64_t k)
{
    for (size_t j = 0; j < n_ops; j++) {
        const KernelOp *op = &ops[j];
        const KernelComponent *c = &components[op->component];
        int32_t status;
        switch (op->kind) {
        case OP_GET:
            status = component_get(c, op->type, op->vr, op->n, op->values);
            if (status > fmi2Warning) return stop_at(stop, k, STOP_STATUS, j, status, 0);
            if (op->check) {
                int32_t bad = first_non_finite((const double *)op->values, op->n);
                if (bad >= 0) return stop_at(stop, k, STOP_NON_FINITE, j, 0, bad);
            }
            break;
        case OP_SET:
            status = component_set(c, op->type, op->vr, op->n, op->values);
            if (status > fmi2Warning) return stop_at(stop, k, STOP_STATUS, j, status, 0);
            break;
        case OP_STEP: {
            int32_t terminate = 0;
            status = component_step(c, t, h, &terminate);
            if (status > fmi2Warning) return stop_at(stop, k, STOP_STATUS, j, status, 0);
            if (terminate) return stop_at(stop, k, STOP_TERMINATION, j, status, 0);
            break;
        }
        case OP_ADD:
            for (size_t i = 0; i < op->n; i++) ((double *)op->values)[op->index[i]] += samples[op->offset + i];
            break;
        default:
            return stop_at(stop, k, STOP_BAD_PLAN, j, 0, 0);
        }
    }
    return 0;
}

/* Run the points k_begin <= k < k_end (k_end <= steps + 1): at each, record if it is a record
   point, stop at k = steps, else take the step from t_k. rows holds max_rows rows of
   1 + width doubles. Returns stop->reason: STOP_CHUNK (k_end reached), STOP_DONE (the stop
   time was recorded), or why it failed, with stop->k, op, status and column saying where. */
int32_t kernel_run(const KernelComponent *components, const KernelOp *ops, size_t n_ops, const KernelPlan *plan,
                   int64_t k_begin, int64_t k_end, double *rows, int64_t max_rows, KernelStop *stop)
{
    const size_t stride = 1 + plan->width;
    stop->rows = 0;
    if (k_begin < 0 || k_end > plan->steps + 1 || plan->every < 1 || (plan->n_record > 0 && rows == NULL))
        return stop_at(stop, k_begin, STOP_BAD_PLAN, 0, 0, 0);
    for (int64_t k = k_begin; k < k_end; k++) {
        const double t = plan->t0 + (double)k * plan->h;
        if (plan->n_record > 0 && (k % plan->every == 0 || k == plan->steps)) {
            if (stop->rows >= max_rows) return stop_at(stop, k, STOP_BAD_PLAN, 0, 0, 0);
            if (record_row(components, plan, t, rows + (size_t)stop->rows * stride, stop, k)) return stop->reason;
            stop->rows++;
        }
        if (k == plan->steps) return stop_at(stop, k, STOP_DONE, 0, 0, 0);
        const double *samples = plan->samples ? plan->samples + (size_t)(k - k_begin) * plan->sample_width : NULL;
        if (step_all(components, ops, n_ops, samples, t, plan->h, stop, k)) return stop->reason;
    }
    return stop_at(stop, k_end, STOP_CHUNK, 0, 0, 0);
}

/* sizeof the structs, for the Python side to check its mirrors (0: unknown) */
size_t kernel_struct_size(int32_t which)
{
    switch (which) {
    case 0: return sizeof(KernelComponent);
    case 1: return sizeof(KernelOp);
    case 2: return sizeof(KernelPlan);
    case 3: return sizeof(KernelStop);
    default: return 0;
    }
}
