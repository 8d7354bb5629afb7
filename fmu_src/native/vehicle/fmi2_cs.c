/* FMI 2.0 Co-Simulation native C build of the quarter vehicle (QuarterVehicle-native.fmu).
 *
 * One translation unit: compile this file with sources/ on the include path (C99, libm).
 * The model and its per-model interface are qv_instance.c; the FMI 2.0 API is nat_fmi2.c,
 * written once for every native model (the brake twin's too). Memory comes from calloc/free
 * (canNotUseMemoryManagementFunctions is true in the modelDescription, as in the pythonfmu
 * build). */
#include "qv_instance.c"

#define NAT_HOST_MEMORY 0 /* canNotUseMemoryManagementFunctions="true": calloc/free */
#include "nat_fmi2.c"
