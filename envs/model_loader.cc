#include "envs/model_loader.h"

#include <cmath>
#include <cstring>
#include <mutex>

#include "core/error.h"

namespace afb::envs {

ModelPtr LoadModelFromXml(std::string_view xml, const std::string& name) {
  static std::mutex mutex;
  const std::lock_guard<std::mutex> lock(mutex);

  // put the text into a one-file VFS (the struct is ~2 MB: heap, not stack)
  auto vfs = std::make_unique<mjVFS>();
  mj_defaultVFS(vfs.get());
  const std::string file = name + ".xml";
  const int made = mj_makeEmptyFileVFS(vfs.get(), file.c_str(), static_cast<int>(xml.size()));
  AFB_CHECK_EQ(made, 0, "MuJoCo VFS could not hold {}", file);
  const int index = mj_findFileVFS(vfs.get(), file.c_str());
  AFB_CHECK_GE(index, 0, "MuJoCo VFS lost {}", file);
  std::memcpy(vfs->filedata[index], xml.data(), xml.size());

  // compile
  char error[1024] = "";
  mjModel* m = mj_loadXML(file.c_str(), vfs.get(), error, sizeof(error));
  mj_deleteVFS(vfs.get());
  if (!m) Fail("MuJoCo could not compile the embedded model '{}': {}", name, error);
  return ModelPtr(m);
}

namespace {

// Volume and principal inertia per unit density of geom g, in the geom's frame (z: the axis of
// capsules and cylinders). `legacy`: capsules as MuJoCo <= 2.1.1 computed them.
bool GeomUnitInertia(const mjModel* m, int g, bool legacy, double* volume, double inertia[3]) {
  const mjtNum* s = m->geom_size + 3 * g;
  const double pi = mjPI;
  switch (m->geom_type[g]) {
    case mjGEOM_SPHERE: {
      *volume = 4.0 / 3.0 * pi * s[0] * s[0] * s[0];
      inertia[0] = inertia[1] = inertia[2] = *volume * 0.4 * s[0] * s[0];
      return true;
    }
    case mjGEOM_CAPSULE: {
      const double r = s[0], height = 2.0 * s[1];
      if (legacy) {  // a cylinder of length 2h + r
        const double len = height + r;
        *volume = pi * r * r * len;
        inertia[0] = inertia[1] = *volume * (3.0 * r * r + len * len) / 12.0;
        inertia[2] = *volume * r * r / 2.0;
      } else {  // the cylinder plus two hemispheres (parallel-axis theorem)
        const double cyl = pi * r * r * height, sph = 4.0 / 3.0 * pi * r * r * r;
        *volume = cyl + sph;
        inertia[0] = inertia[1] =
            cyl * (3.0 * r * r + height * height) / 12.0 +
            sph * (0.4 * r * r + height * height / 4.0 + 3.0 * height * r / 8.0);
        inertia[2] = cyl * r * r / 2.0 + sph * 0.4 * r * r;
      }
      return true;
    }
    case mjGEOM_CYLINDER: {
      const double r = s[0], height = 2.0 * s[1];
      *volume = pi * r * r * height;
      inertia[0] = inertia[1] = *volume * (3.0 * r * r + height * height) / 12.0;
      inertia[2] = *volume * r * r / 2.0;
      return true;
    }
    case mjGEOM_BOX: {
      *volume = 8.0 * s[0] * s[1] * s[2];
      inertia[0] = *volume * (s[1] * s[1] + s[2] * s[2]) / 3.0;
      inertia[1] = *volume * (s[0] * s[0] + s[2] * s[2]) / 3.0;
      inertia[2] = *volume * (s[0] * s[0] + s[1] * s[1]) / 3.0;
      return true;
    }
    case mjGEOM_ELLIPSOID: {
      *volume = 4.0 / 3.0 * pi * s[0] * s[1] * s[2];
      inertia[0] = *volume * (s[1] * s[1] + s[2] * s[2]) / 5.0;
      inertia[1] = *volume * (s[0] * s[0] + s[2] * s[2]) / 5.0;
      inertia[2] = *volume * (s[0] * s[0] + s[1] * s[1]) / 5.0;
      return true;
    }
    default:
      return false;
  }
}

// Body b's geoms at `density` combined: mass, centre of mass and full inertia tensor about it,
// in the body frame.
void BodyInertia(const mjModel* m, int b, double density, bool legacy, double* mass, double com[3],
                 double tensor[9]) {
  *mass = 0;
  for (int k = 0; k < 3; ++k) com[k] = 0;
  for (int k = 0; k < 9; ++k) tensor[k] = 0;
  const int g0 = m->body_geomadr[b], ng = m->body_geomnum[b];
  for (int g = g0; g < g0 + ng; ++g) {
    double v, in[3];
    GeomUnitInertia(m, g, legacy, &v, in);
    *mass += density * v;
    for (int k = 0; k < 3; ++k) com[k] += density * v * m->geom_pos[3 * g + k];
  }
  for (int k = 0; k < 3; ++k) com[k] /= *mass;
  for (int g = g0; g < g0 + ng; ++g) {
    double v, in[3], rot[9];
    GeomUnitInertia(m, g, legacy, &v, in);
    mju_quat2Mat(rot, m->geom_quat + 4 * g);
    const double mg = density * v;
    double d[3];
    for (int k = 0; k < 3; ++k) d[k] = m->geom_pos[3 * g + k] - com[k];
    const double dd = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) {
        double t = 0;  // R diag(in) R^T
        for (int k = 0; k < 3; ++k) t += rot[3 * i + k] * density * in[k] * rot[3 * j + k];
        tensor[3 * i + j] += t + mg * ((i == j ? dd : 0.0) - d[i] * d[j]);
      }
  }
}

}  // namespace

double SetTotalMassOf(std::string_view xml) {
  const size_t compiler = xml.find("<compiler");
  if (compiler == std::string_view::npos) return 0;
  const std::string_view element = xml.substr(compiler, xml.find('>', compiler) - compiler);
  const std::string_view key = "settotalmass=\"";
  const size_t at = element.find(key);
  if (at == std::string_view::npos) return 0;
  return std::stod(std::string(element.substr(at + key.size())));
}

void UseLegacyCapsuleInertia(mjModel* m, const std::string& name, double total_mass) {
  for (int b = 1; b < m->nbody; ++b) {
    const int g0 = m->body_geomadr[b], ng = m->body_geomnum[b];
    if (ng <= 0) continue;
    // the density the compiler used, from its exact-rule mass
    double volume = 0;
    for (int g = g0; g < g0 + ng; ++g) {
      double v, in[3];
      if (!GeomUnitInertia(m, g, false, &v, in))
        Fail(
            "{}: legacy capsule inertia: body {} has a geom of type {} (only spheres, capsules, "
            "cylinders, boxes and ellipsoids)",
            name, b, m->geom_type[g]);
      volume += v;
    }
    const double density = m->body_mass[b] / volume;
    // the compiled inertia must be the geoms' at that density (no <inertial>, one density)
    double mass, com[3], tensor[9], rot[9];
    BodyInertia(m, b, density, false, &mass, com, tensor);
    mju_quat2Mat(rot, m->body_iquat + 4 * b);
    double scale = 0, worst = 0;  // relative to the largest principal moment / the body size
    for (int k = 0; k < 3; ++k) scale = std::fmax(scale, m->body_inertia[3 * b + k]);
    for (int k = 0; k < 3; ++k)
      worst = std::fmax(worst, std::fabs(com[k] - m->body_ipos[3 * b + k]) /
                                   std::fmax(std::sqrt(scale / mass), 1e-9));
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) {
        double t = 0;
        for (int k = 0; k < 3; ++k)
          t += rot[3 * i + k] * m->body_inertia[3 * b + k] * rot[3 * j + k];
        worst = std::fmax(worst, std::fabs(t - tensor[3 * i + j]) / scale);
      }
    if (!(worst < 1e-6))
      Fail(
          "{}: legacy capsule inertia: body {}'s compiled inertia is not its geoms' at one density "
          "(explicit <inertial> or mixed densities); mismatch {:.3g}",
          name, b, worst);
    // the old rule
    BodyInertia(m, b, density, true, &mass, com, tensor);
    double eigval[3], eigvec[9], quat[4];
    mju_eig3(eigval, eigvec, quat, tensor);
    m->body_mass[b] = mass;
    for (int k = 0; k < 3; ++k) {
      m->body_ipos[3 * b + k] = com[k];
      m->body_inertia[3 * b + k] = eigval[k];
    }
    for (int k = 0; k < 4; ++k) m->body_iquat[4 * b + k] = quat[k];
  }
  if (total_mass > 0) {
    double sum = 0;
    for (int b = 1; b < m->nbody; ++b) sum += m->body_mass[b];
    const double scale = total_mass / sum;
    for (int b = 1; b < m->nbody; ++b) {
      m->body_mass[b] *= scale;
      for (int k = 0; k < 3; ++k) m->body_inertia[3 * b + k] *= scale;
    }
  }
  mjData* d = mj_makeData(m);
  AFB_CHECK(d != nullptr, "{}: mj_makeData failed", name);
  mj_setConst(m, d);
  mj_deleteData(d);
}

}  // namespace afb::envs
