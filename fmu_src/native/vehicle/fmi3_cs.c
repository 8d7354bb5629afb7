/* FMI 3.0 Co-Simulation native C build of the quarter vehicle (QuarterVehicle-fmi3.fmu).
 *
 * One translation unit: compile this file with sources/ on the include path (C99, libm;
 * sources/buildDescription.xml). The model and its per-model interface are qv_instance.c, the
 * same as the FMI 2.0 build's; the FMI 3.0 API is nat_fmi3.c, written once for every native
 * model (the brake twin's too). Variables: those of the FMI 2.0 build with the same value
 * references (Real -> Float64, Integer -> Int32), plus the independent variable time at value
 * reference QV_N_VARS. */
#include "qv_instance.c"
#include "nat_fmi3.c"
