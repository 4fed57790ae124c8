/* Test-only, compiled into the plant's twin library (tests/helpers/twin_library.py), never into an FMU: the size
   of the plant's ModelState, which the differential test holds. */
#include "model.h"

size_t twin_sizeof_model_state(void)
{
    return sizeof(ModelState);
}
