/* FMI 3.0 Co-Simulation API of the native twin (DiscBrake7DOF-fmi3.fmu), over the same
 * instance (dbk_instance.c) and model as the FMI 2.0 build: one translation unit, compile
 * fmi3_cs.c with sources/ on the include path (C99, libm; sources/buildDescription.xml).
 *
 * The FMI 3.0 API itself is nat_fmi3.c, written once for every native model (the quarter
 * vehicle's too), over the brake's per-model interface at the end of dbk_instance.c.
 * Variables: those of the FMI 2.0 build with the same value references (Real -> Float64,
 * Integer -> Int32, Boolean -> Boolean), plus the independent variable time at value
 * reference DBK_N_VARS. No event mode, no early return, no intermediate update, no clocks:
 * what the modelDescription does not offer is refused with fmi3Error and the reason.
 */
#include "dbk_instance.c"
#include "dbk_me.c" /* Model Exchange: the brake's side of nat_fmi3.c's ME functions */

#include "nat_fmi3.c"
