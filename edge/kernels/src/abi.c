#include "kernels.h"

/* bumped whenever a kernel's signature changes; edge/kernels/__init__.py refuses a stale build */
int ae_abi_version(void) { return 1; }
