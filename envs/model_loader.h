// Loading MJCF text into an mjModel through MuJoCo's virtual file system (no files on disk).
#pragma once

#include <mujoco/mujoco.h>

#include <memory>
#include <string>
#include <string_view>

namespace afb::envs {

struct ModelDeleter {
  void operator()(mjModel* m) const { mj_deleteModel(m); }
};
struct DataDeleter {
  void operator()(mjData* d) const { mj_deleteData(d); }
};
using ModelPtr = std::unique_ptr<mjModel, ModelDeleter>;
using DataPtr = std::unique_ptr<mjData, DataDeleter>;

// Compiles `xml` (named `name` in messages, e.g. "hopper"); throws afb::Error with MuJoCo's
// message on failure. Serialized internally: MuJoCo 2.2's XML parser is not thread-safe.
ModelPtr LoadModelFromXml(std::string_view xml, const std::string& name);

// Replaces the body masses and inertias that MuJoCo 2.2's compiler derived from the geoms
// (inertiafromgeom) with what MuJoCo up to 2.1.1 derived, then recomputes the model's
// constants (mj_setConst). The one difference is the capsule: before 2.1.2 its mass and
// inertia were those of a cylinder spanning the middle section plus r/2 at either end
// (length 2h + r); 2.1.2 made them exact (cylinder plus two hemispheres). The D4RL datasets
// and the gym-era published learning curves come from the old rule (facts.md §3). Spheres,
// boxes, cylinders and ellipsoids keep their (unchanged) formulas; every body's geoms must
// share one density, and bodies with an explicit <inertial> or mesh geoms are refused.
// total_mass > 0 (the model's <compiler settotalmass>, which mjModel does not keep): every mass
// and inertia is then scaled so the masses add up to it again, as the compiler does.
void UseLegacyCapsuleInertia(mjModel* m, const std::string& name, double total_mass = 0);

// The settotalmass attribute of the XML's <compiler> element, or 0 when it has none.
double SetTotalMassOf(std::string_view xml);

}  // namespace afb::envs
