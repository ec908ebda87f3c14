// Eight parametric classes (z is up, sizes in arbitrary units near 1).
#include <algorithm>
#include <filesystem>
#include <iterator>
#include <numbers>

#include "engine/common/random.h"
#include "engine/generator/primitives.h"
#include "engine/generator/procedural_variants.h"
#include "shapedb/generator.h"

namespace shapedb {
namespace {

using engine::MeshAssembler;
using engine::Rng;
using V3 = Eigen::Vector3d;

// Seat, four legs, a backrest of slats or a panel, sometimes armrests.
void Chair(Rng& r, MeshAssembler& m) {
  const double w = r.Uniform(0.8, 1.1), d = r.Uniform(0.8, 1.1), h = r.Uniform(0.8, 1.1);
  const double t = r.Uniform(0.06, 0.1), leg = r.Uniform(0.04, 0.07);
  m.AddBox(V3(0, 0, h), V3(w / 2, d / 2, t / 2));
  for (int i = 0; i < 4; ++i) {
    const double x = (i & 1 ? 1 : -1) * (w / 2 - leg), y = (i & 2 ? 1 : -1) * (d / 2 - leg);
    if (r.Uniform() < 0.5)
      m.AddBox(V3(x, y, h / 2), V3(leg, leg, h / 2));
    else
      m.AddFrustum(V3(x, y, 0), V3(x, y, h), leg, leg, 12);
  }
  const double back = r.Uniform(0.8, 1.3);
  const double lean = r.Uniform(0.0, 0.25);
  const Eigen::Matrix3d tilt = Eigen::AngleAxisd(-lean, V3::UnitX()).toRotationMatrix();
  const V3 back_center(0, -d / 2 + t / 2 - std::sin(lean) * back / 2, h + back / 2);
  if (r.Uniform() < 0.5) {
    m.AddBox(back_center, V3(w / 2, t / 2, back / 2), tilt);
  } else {
    const int slats = static_cast<int>(r.UniformInt(3, 5));
    for (int s = 0; s < slats; ++s) {
      const double x = -w / 2 + leg + (w - 2 * leg) * s / (slats - 1);
      m.AddBox(back_center + V3(x, 0, 0), V3(leg * 0.8, t / 2, back / 2), tilt);
    }
    m.AddBox(back_center + tilt * V3(0, 0, back / 2), V3(w / 2, t / 2, 0.06), tilt);
  }
  if (r.Uniform() < 0.4) {
    for (int s = -1; s <= 1; s += 2) {
      m.AddBox(V3(s * (w / 2 - leg), 0, h + 0.3), V3(leg, d / 2, 0.03));
      m.AddBox(V3(s * (w / 2 - leg), d / 2 - leg, h + 0.15), V3(leg, leg, 0.15));
    }
  }
}

// A rectangular or round top on four legs or one pedestal.
void Table(Rng& r, MeshAssembler& m) {
  const double h = r.Uniform(0.9, 1.2), t = r.Uniform(0.05, 0.1);
  const bool round = r.Uniform() < 0.4;
  if (round) {
    const double rad = r.Uniform(0.9, 1.3);
    m.AddFrustum(V3(0, 0, h - t), V3(0, 0, h), rad, rad, 32);
    if (r.Uniform() < 0.5) {
      m.AddFrustum(V3(0, 0, 0), V3(0, 0, h - t), 0.08, 0.08, 16);
      m.AddFrustum(V3(0, 0, 0), V3(0, 0, 0.06), rad * 0.5, rad * 0.45, 24);
      return;
    }
  }
  const double w = round ? 1.2 : r.Uniform(1.4, 2.4), d = round ? 1.2 : r.Uniform(0.8, 1.3);
  if (!round) m.AddBox(V3(0, 0, h - t / 2), V3(w / 2, d / 2, t / 2));
  const double leg = r.Uniform(0.04, 0.08);
  for (int i = 0; i < 4; ++i) {
    const double x = (i & 1 ? 1 : -1) * (w / 2 - 2 * leg), y = (i & 2 ? 1 : -1) * (d / 2 - 2 * leg);
    m.AddBox(V3(x, y, (h - t) / 2), V3(leg, leg, (h - t) / 2));
  }
  if (r.Uniform() < 0.5) m.AddBox(V3(0, 0, h * 0.25), V3(w / 2 - 2 * leg, 0.03, 0.03));
}

// Fuselage, swept wings, tail fin, stabilizers, optional engines.
void Airplane(Rng& r, MeshAssembler& m) {
  const double len = r.Uniform(3.0, 4.0), rad = r.Uniform(0.18, 0.28);
  m.AddEllipsoid(V3::Zero(), V3(rad, rad, len / 2),
                 Eigen::AngleAxisd(std::numbers::pi / 2, V3::UnitY()).toRotationMatrix(), 10, 20);
  const double span = r.Uniform(1.4, 2.2), chord = r.Uniform(0.4, 0.7), sweep = r.Uniform(0.0, 0.6);
  const double wx = r.Uniform(-0.3, 0.2) * len / 2;
  for (int s = -1; s <= 1; s += 2) {
    const Eigen::Matrix3d rot = Eigen::AngleAxisd(s * sweep, V3::UnitZ()).toRotationMatrix();
    m.AddBox(V3(wx, 0, 0) + rot * V3(0, s * span / 2, 0), V3(chord / 2, span / 2, 0.03), rot);
    if (r.Uniform() < 0.6) {
      m.AddFrustum(V3(wx + chord * 0.6, s * span * 0.35, -0.15), V3(wx - chord * 0.4, s * span * 0.35, -0.15), 0.09,
                   0.08, 14);
    }
    m.AddBox(V3(-len / 2 + 0.25, s * 0.35, 0.05), V3(0.18, 0.35, 0.02));
  }
  const double fin = r.Uniform(0.4, 0.7);
  m.AddBox(V3(-len / 2 + 0.25, 0, fin / 2), V3(0.22, 0.025, fin / 2));
}

// An open cylindrical cup with a bottom, wall thickness and a torus-arc handle.
void Mug(Rng& r, MeshAssembler& m) {
  const double rad = r.Uniform(0.35, 0.5), h = r.Uniform(0.7, 1.1), wall = 0.04;
  const double taper = r.Uniform(0.85, 1.1);
  m.AddFrustum(V3(0, 0, 0), V3(0, 0, h), rad, rad * taper, 28, false);
  m.AddFrustum(V3(0, 0, wall), V3(0, 0, h), rad - wall, rad * taper - wall, 28, false);
  m.AddFrustum(V3(0, 0, 0), V3(0, 0, wall), rad, rad, 28, true);
  const double hr = r.Uniform(0.18, 0.28) * h;
  m.AddTorusArc(V3(rad * (1 + taper) / 2, 0, h / 2), V3::UnitX(), V3::UnitZ(), hr, r.Uniform(0.03, 0.05),
                -std::numbers::pi / 2, std::numbers::pi / 2);
}

// Base, pole (sometimes bent), conical shade and a bulb.
void Lamp(Rng& r, MeshAssembler& m) {
  const double h = r.Uniform(1.4, 2.0);
  m.AddFrustum(V3(0, 0, 0), V3(0, 0, 0.06), r.Uniform(0.25, 0.4), r.Uniform(0.2, 0.3), 24);
  V3 top(0, 0, h);
  if (r.Uniform() < 0.4) {
    const V3 mid(0, 0, h * 0.6);
    m.AddFrustum(V3(0, 0, 0.06), mid, 0.03, 0.03, 10);
    top = mid + V3(r.Uniform(0.3, 0.5), 0, h * 0.3);
    m.AddFrustum(mid, top, 0.03, 0.03, 10);
  } else {
    m.AddFrustum(V3(0, 0, 0.06), top, 0.03, 0.03, 10);
  }
  const double shade = r.Uniform(0.3, 0.5);
  m.AddFrustum(top + V3(0, 0, -shade * 0.6), top + V3(0, 0, shade * 0.4), shade, shade * r.Uniform(0.4, 0.7), 24,
               false);
  m.AddEllipsoid(top, V3(0.1, 0.1, 0.14), Eigen::Matrix3d::Identity(), 8, 12);
}

// Body, cabin and four wheels.
void Car(Rng& r, MeshAssembler& m) {
  const double len = r.Uniform(3.4, 4.6), w = r.Uniform(1.5, 1.9), bh = r.Uniform(0.5, 0.7);
  const double wheel = r.Uniform(0.3, 0.4), clearance = wheel * 0.9;
  m.AddBox(V3(0, 0, clearance + bh / 2), V3(len / 2, w / 2, bh / 2));
  const double cl = len * r.Uniform(0.4, 0.6), ch = r.Uniform(0.4, 0.6);
  m.AddBox(V3(r.Uniform(-0.3, 0.1) * len / 2, 0, clearance + bh + ch / 2), V3(cl / 2, w / 2 * 0.9, ch / 2));
  for (int i = 0; i < 4; ++i) {
    const double x = (i & 1 ? 1 : -1) * (len / 2 - wheel * 1.4), y = (i & 2 ? 1 : -1) * (w / 2);
    m.AddFrustum(V3(x, y - 0.12, wheel), V3(x, y + 0.12, wheel), wheel, wheel, 20);
  }
}

// Body, shoulder, neck and cap.
void Bottle(Rng& r, MeshAssembler& m) {
  const double rad = r.Uniform(0.25, 0.4), body = r.Uniform(1.0, 1.6), shoulder = r.Uniform(0.2, 0.4);
  const double neck_r = r.Uniform(0.07, 0.12), neck = r.Uniform(0.25, 0.5);
  m.AddFrustum(V3(0, 0, 0), V3(0, 0, body), rad, rad, 28);
  m.AddFrustum(V3(0, 0, body), V3(0, 0, body + shoulder), rad, neck_r, 28, false);
  m.AddFrustum(V3(0, 0, body + shoulder), V3(0, 0, body + shoulder + neck), neck_r, neck_r, 16);
  m.AddFrustum(V3(0, 0, body + shoulder + neck), V3(0, 0, body + shoulder + neck + 0.08), neck_r * 1.2, neck_r * 1.2,
               16);
}

// A trunk with a round crown of blobs or a conifer's stacked cones.
void Tree(Rng& r, MeshAssembler& m) {
  const double trunk = r.Uniform(0.8, 1.4), tr = r.Uniform(0.08, 0.15);
  m.AddFrustum(V3(0, 0, 0), V3(0, 0, trunk), tr * 1.3, tr, 14);
  if (r.Uniform() < 0.5) {
    const double cr = r.Uniform(0.6, 0.9);
    m.AddEllipsoid(V3(0, 0, trunk + cr * 0.8), V3(cr, cr, cr * r.Uniform(0.8, 1.2)));
    const int blobs = static_cast<int>(r.UniformInt(2, 4));
    for (int b = 0; b < blobs; ++b) {
      const double a = r.Uniform(0, 2 * std::numbers::pi);
      m.AddEllipsoid(V3(std::cos(a) * cr * 0.6, std::sin(a) * cr * 0.6, trunk + cr * r.Uniform(0.4, 1.0)),
                     V3::Constant(cr * r.Uniform(0.4, 0.6)), Eigen::Matrix3d::Identity(), 8, 12);
    }
  } else {
    const int tiers = static_cast<int>(r.UniformInt(3, 5));
    double z = trunk * 0.7, rad = r.Uniform(0.7, 1.0);
    for (int k = 0; k < tiers; ++k) {
      m.AddFrustum(V3(0, 0, z), V3(0, 0, z + rad * 1.1), rad, 0.0, 20);
      z += rad * 0.55;
      rad *= 0.75;
    }
  }
}

using ClassDef = engine::ProceduralClassDef;

constexpr ClassDef kClasses[] = {
    {"chair", "furniture", Chair},   {"table", "furniture", Table},
    {"lamp", "furniture", Lamp},     {"airplane", "vehicle", Airplane},
    {"car", "vehicle", Car},         {"mug", "container", Mug},
    {"bottle", "container", Bottle}, {"tree", "", Tree},
};

Eigen::Matrix3d RandomRotation(Rng& r) {
  // A uniformly random rotation from a random unit quaternion.
  Eigen::Quaterniond q(r.Normal(), r.Normal(), r.Normal(), r.Normal());
  q.normalize();
  return q.toRotationMatrix();
}

// The first `count` classes: the base eight, then the variants.
std::vector<ClassDef> ClassesUpTo(int count) {
  std::vector<ClassDef> out(std::begin(kClasses), std::end(kClasses));
  for (const ClassDef& c : engine::ProceduralVariantClasses()) out.push_back(c);
  out.resize(std::min(out.size(), static_cast<std::size_t>(std::max(count, 0))));
  return out;
}

}  // namespace

int ProceduralClassCount() { return static_cast<int>(std::size(kClasses) + engine::ProceduralVariantClasses().size()); }

std::vector<std::string> ProceduralClasses(int count) {
  std::vector<std::string> out;
  for (const ClassDef& c : ClassesUpTo(count)) out.emplace_back(c.name);
  return out;
}

Result<Mesh> GenerateShape(std::string_view class_name, std::uint64_t seed, bool random_pose) {
  for (const ClassDef& c : ClassesUpTo(ProceduralClassCount())) {
    if (class_name != c.name) continue;
    Rng r(seed);
    MeshAssembler m;
    c.build(r, m);
    if (random_pose) {
      const Eigen::Matrix3d rot = RandomRotation(r);
      const double scale = std::exp(r.Uniform(std::log(0.5), std::log(2.0)));
      m.Transform(rot, scale, V3(r.Uniform(-5, 5), r.Uniform(-5, 5), r.Uniform(-5, 5)));
    }
    return m.Build();
  }
  return Status::NotFound("no procedural class named '" + std::string(class_name) + "'");
}

ProceduralSet GenerateProceduralSet(const ProceduralOptions& options) {
  ProceduralSet set;
  const std::vector<ClassDef> classes = ClassesUpTo(options.classes);
  std::vector<std::string> parents;
  for (const ClassDef& c : classes) {
    if (*c.parent && std::find(parents.begin(), parents.end(), c.parent) == parents.end()) {
      parents.emplace_back(c.parent);
      set.classification.classes.push_back(ClassNode{c.parent, "", {}});
    }
  }
  std::int64_t id = options.first_id;
  for (const ClassDef& c : classes) {
    ClassNode node{c.name, c.parent, {}};
    for (int k = 0; k < options.models_per_class; ++k, ++id) {
      const std::uint64_t seed = engine::DeriveSeed(options.seed, static_cast<std::uint64_t>(id));
      ProceduralModel model;
      model.id = std::to_string(id);
      model.class_name = c.name;
      model.mesh = GenerateShape(c.name, seed, options.random_pose).value();
      node.models.push_back(model.id);
      set.models.push_back(std::move(model));
    }
    set.classification.classes.push_back(std::move(node));
  }
  return set;
}

Result<Classification> WriteProceduralSet(const std::string& dir, const ProceduralOptions& options) {
  ProceduralSet set = GenerateProceduralSet(options);
  namespace fs = std::filesystem;
  for (const ProceduralModel& m : set.models) {
    const fs::path folder =
        fs::path(dir) / "db" / std::to_string(std::stoll(m.id) / 100) / ("m" + m.id);  // ids are ours
    std::error_code ec;
    fs::create_directories(folder, ec);
    if (ec) return Status::IOError(folder.string() + ": cannot create: " + ec.message());
    SHAPEDB_RETURN_IF_ERROR(WriteMeshFile((folder / ("m" + m.id + ".off")).string(), m.mesh));
  }
  const std::string cla_path = (fs::path(dir) / "procedural.cla").string();
  const std::string text = FormatClassification(set.classification);
  FILE* f = std::fopen(cla_path.c_str(), "wb");
  if (f == nullptr) return Status::IOError(cla_path + ": cannot create");
  const bool ok = std::fwrite(text.data(), 1, text.size(), f) == text.size();
  if (std::fclose(f) != 0 || !ok) return Status::IOError(cla_path + ": write failed");
  return std::move(set.classification);
}

}  // namespace shapedb
