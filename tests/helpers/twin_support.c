/* Test-only, compiled into the twin library (tests/twins/twin_library.py), never into an FMU: the sizes of the
   structs the differential tests hold for the C twins. */
#include "model.h"
#include "sampled.h"

size_t twin_sizeof_model_state(void)
{
    return sizeof(ModelState);
}

size_t twin_sizeof_trajectory(void)
{
    return sizeof(Trajectory);
}
