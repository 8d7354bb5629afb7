/* FMI 2.0 Co-Simulation and Model Exchange plumbing of the native twin (DiscBrake7DOF-native.fmu;
 * ME: dbk_me.c).
 *
 * The FMI 2.0 API itself is nat_fmi2.c, written once for every native model (the quarter
 * vehicle's too), over the brake's per-model interface at the end of dbk_instance.c (shared
 * with the FMI 3.0 build, fmi3_cs.c over nat_fmi3.c). The variable table (dbk_interface_gen.h,
 * generated from discbrake7dof/interface.py and the reference build's modelDescription.xml) and
 * the model (dbk_model.c, whose equations are generated from physics.py) are included there, so
 * the FMU's sources are one translation unit: compile fmi2_cs.c with sources/ on the include
 * path (C99, libm).
 *
 * Behaviour follows the pythonfmu FMU (fmu_src/fmi_slave.py, fmu_src/DiscBrake7DOF.py):
 * Reals set by the host must be finite; parameters are checked when the model starts
 * (exit of initialization mode, or a read before it); a refused call logs its reason with
 * fmi2Error status and changes nothing; outputs are brought up to date on the first read
 * after an input changed; the live eigenvalues are formed on their first read after the
 * inputs changed. The FMU state is a copy of the instance's values and model.
 */
#include "dbk_instance.c"
#include "dbk_me.c" /* Model Exchange: the brake's side of nat_fmi2.c's ME functions */

#define NAT_HOST_MEMORY 1 /* the host's allocateMemory/freeMemory */
#include "nat_fmi2.c"
