// Thirty-two more parametric classes for collections larger than the base eight: variants of
// the base classes' families with a part structure of their own (a stool has no back, a
// pitcher a spout, a helicopter a rotor), so that a collection of 40 classes is not
// separable by size or outline alone and distinction has work to do. z is up, sizes near 1.
#include "engine/generator/procedural_variants.h"

#include <cmath>
#include <numbers>

namespace shapedb::engine {
namespace {

using V3 = Eigen::Vector3d;
constexpr double kPi = std::numbers::pi;

Eigen::Matrix3d RotZ(double a) { return Eigen::AngleAxisd(a, V3::UnitZ()).toRotationMatrix(); }
Eigen::Matrix3d RotY(double a) { return Eigen::AngleAxisd(a, V3::UnitY()).toRotationMatrix(); }
Eigen::Matrix3d RotX(double a) { return Eigen::AngleAxisd(a, V3::UnitX()).toRotationMatrix(); }

// n legs of half-width `leg` and height h at the corners of a w x d rectangle.
void Legs(MeshAssembler& m, double w, double d, double h, double leg) {
  for (int i = 0; i < 4; ++i) {
    const double x = (i & 1 ? 1 : -1) * (w / 2 - leg), y = (i & 2 ? 1 : -1) * (d / 2 - leg);
    m.AddBox(V3(x, y, h / 2), V3(leg, leg, h / 2));
  }
}

// Wheels of radius r at (x, +-y) for every x.
void Wheels(MeshAssembler& m, const std::vector<double>& xs, double y, double r, double width) {
  for (double x : xs) {
    for (int s = -1; s <= 1; s += 2) m.AddFrustum(V3(x, s * y - width / 2, r), V3(x, s * y + width / 2, r), r, r, 18);
  }
}

// ---- furniture ----

// A round or square seat on three or four splayed legs, no back.
void Stool(Rng& r, MeshAssembler& m) {
  const double h = r.Uniform(0.6, 0.9), rad = r.Uniform(0.2, 0.3);
  m.AddFrustum(V3(0, 0, h), V3(0, 0, h + 0.06), rad, rad, 24);
  const int legs = r.Uniform() < 0.5 ? 3 : 4;
  for (int i = 0; i < legs; ++i) {
    const double a = 2 * kPi * i / legs;
    m.AddFrustum(V3(std::cos(a) * rad * 1.3, std::sin(a) * rad * 1.3, 0),
                 V3(std::cos(a) * rad * 0.7, std::sin(a) * rad * 0.7, h), 0.03, 0.025, 10);
  }
  m.AddTorus(V3(0, 0, h * 0.35), V3::UnitZ(), rad * 1.05, 0.02, 20, 8);
}

// A long seat on two trestles, sometimes a low back rail.
void Bench(Rng& r, MeshAssembler& m) {
  const double len = r.Uniform(1.8, 2.6), d = r.Uniform(0.35, 0.5), h = r.Uniform(0.4, 0.5);
  m.AddBox(V3(0, 0, h), V3(len / 2, d / 2, 0.04));
  for (int s = -1; s <= 1; s += 2) {
    m.AddBox(V3(s * (len / 2 - 0.15), 0, h / 2), V3(0.04, d / 2, h / 2));
  }
  if (r.Uniform() < 0.5) m.AddBox(V3(0, -d / 2, h + 0.35), V3(len / 2, 0.03, 0.08));
}

// A deep seat, thick arms and a high back, all upholstered blocks.
void Armchair(Rng& r, MeshAssembler& m) {
  const double w = r.Uniform(0.9, 1.2), d = r.Uniform(0.8, 1.0), h = r.Uniform(0.4, 0.5);
  m.AddBox(V3(0, 0, h / 2), V3(w / 2, d / 2, h / 2));
  for (int s = -1; s <= 1; s += 2) m.AddBox(V3(s * (w / 2 + 0.1), 0, h * 0.8), V3(0.1, d / 2, h * 0.8));
  m.AddBox(V3(0, -d / 2 + 0.1, h + 0.4), V3(w / 2, 0.1, 0.45));
}

// A chair whose legs stand on two curved runners.
void RockingChair(Rng& r, MeshAssembler& m) {
  const double w = r.Uniform(0.7, 0.9), d = r.Uniform(0.7, 0.9), h = r.Uniform(0.5, 0.6);
  m.AddBox(V3(0, 0, h), V3(w / 2, d / 2, 0.04));
  Legs(m, w, d * 0.8, h, 0.03);
  m.AddBox(V3(0, -d / 2, h + 0.45), V3(w / 2, 0.03, 0.45));
  for (int s = -1; s <= 1; s += 2) {
    m.AddTorusArc(V3(s * (w / 2 - 0.03), 0, 1.2), V3::UnitY(), -V3::UnitZ(), 1.25, 0.03, -0.5, 0.5, 16, 8);
  }
}

// A table with a drawer pedestal on one side.
void Desk(Rng& r, MeshAssembler& m) {
  const double w = r.Uniform(1.2, 1.6), d = r.Uniform(0.6, 0.8), h = r.Uniform(0.7, 0.8);
  m.AddBox(V3(0, 0, h), V3(w / 2, d / 2, 0.03));
  m.AddBox(V3(w / 2 - 0.22, 0, h / 2), V3(0.2, d / 2 - 0.02, h / 2));
  m.AddBox(V3(-w / 2 + 0.04, 0, h / 2), V3(0.03, d / 2 - 0.02, h / 2));
  for (int k = 0; k < 3; ++k) m.AddBox(V3(w / 2 - 0.22, d / 2, h * (0.2 + 0.28 * k)), V3(0.06, 0.02, 0.02));
}

// A low wide top on short legs with a shelf below.
void CoffeeTable(Rng& r, MeshAssembler& m) {
  const double w = r.Uniform(1.0, 1.4), d = r.Uniform(0.5, 0.8), h = r.Uniform(0.35, 0.45);
  m.AddBox(V3(0, 0, h), V3(w / 2, d / 2, 0.04));
  m.AddBox(V3(0, 0, h * 0.3), V3(w / 2 - 0.05, d / 2 - 0.05, 0.02));
  Legs(m, w, d, h, 0.04);
}

// Shelves between two tall sides.
void Bookshelf(Rng& r, MeshAssembler& m) {
  const double w = r.Uniform(0.8, 1.2), d = r.Uniform(0.3, 0.4), h = r.Uniform(1.6, 2.0);
  for (int s = -1; s <= 1; s += 2) m.AddBox(V3(s * w / 2, 0, h / 2), V3(0.02, d / 2, h / 2));
  const int shelves = static_cast<int>(r.UniformInt(4, 6));
  for (int k = 0; k <= shelves; ++k) m.AddBox(V3(0, 0, h * k / shelves), V3(w / 2, d / 2, 0.015));
  m.AddBox(V3(0, -d / 2, h / 2), V3(w / 2, 0.01, h / 2));
}

// A long low box with a mattress and a tall headboard.
void Bed(Rng& r, MeshAssembler& m) {
  const double len = r.Uniform(1.9, 2.2), w = r.Uniform(1.0, 1.6);
  m.AddBox(V3(0, 0, 0.2), V3(len / 2, w / 2, 0.2));
  m.AddBox(V3(0.05, 0, 0.5), V3(len / 2 - 0.05, w / 2 - 0.03, 0.1));
  m.AddBox(V3(-len / 2, 0, 0.55), V3(0.04, w / 2, 0.55));
  m.AddEllipsoid(V3(-len / 2 + 0.25, 0, 0.65), V3(0.15, w * 0.35, 0.06));
}

// ---- lighting ----

// A tall pole on a heavy base with a drum shade at the top.
void FloorLamp(Rng& r, MeshAssembler& m) {
  const double h = r.Uniform(1.7, 2.1);
  m.AddFrustum(V3(0, 0, 0), V3(0, 0, 0.04), 0.2, 0.2, 20);
  m.AddFrustum(V3(0, 0, 0.04), V3(0, 0, h), 0.02, 0.02, 10);
  const double sr = r.Uniform(0.2, 0.3);
  m.AddFrustum(V3(0, 0, h - 0.1), V3(0, 0, h + 0.25), sr, sr, 24, false);
}

// A desk lamp: two arm segments at an angle and a cone head pointing down.
void DeskLamp(Rng& r, MeshAssembler& m) {
  m.AddBox(V3(0, 0, 0.02), V3(0.12, 0.1, 0.02));
  const double a1 = r.Uniform(0.2, 0.5), a2 = r.Uniform(1.0, 1.5), l1 = r.Uniform(0.35, 0.45), l2 = r.Uniform(0.3, 0.4);
  const V3 elbow = V3(std::sin(a1) * l1, 0, 0.04 + std::cos(a1) * l1);
  const V3 head = elbow + V3(std::sin(a2) * l2, 0, std::cos(a2) * l2);
  m.AddFrustum(V3(0, 0, 0.04), elbow, 0.015, 0.015, 8);
  m.AddFrustum(elbow, head, 0.015, 0.015, 8);
  m.AddEllipsoid(elbow, V3::Constant(0.03), Eigen::Matrix3d::Identity(), 6, 8);
  m.AddFrustum(head, head + V3(0.05, 0, -0.14), 0.03, 0.1, 16, false);
}

// A shade and bulb hanging from a ceiling disc on a long cord.
void PendantLamp(Rng& r, MeshAssembler& m) {
  const double cord = r.Uniform(0.8, 1.4), sr = r.Uniform(0.2, 0.35);
  m.AddFrustum(V3(0, 0, cord), V3(0, 0, cord + 0.04), 0.08, 0.08, 16);
  m.AddFrustum(V3(0, 0, 0.25), V3(0, 0, cord), 0.006, 0.006, 6);
  if (r.Uniform() < 0.5) {
    m.AddEllipsoid(V3(0, 0, 0.2), V3(sr, sr, sr * 0.6), Eigen::Matrix3d::Identity(), 10, 20);
  } else {
    m.AddFrustum(V3(0, 0, 0.0), V3(0, 0, 0.28), sr, sr * 0.2, 24, false);
  }
  m.AddEllipsoid(V3(0, 0, 0.08), V3(0.06, 0.06, 0.08), Eigen::Matrix3d::Identity(), 8, 10);
}

// A square lantern: a frame of four posts, a glass box, a pyramid roof and a ring on top.
void Lantern(Rng& r, MeshAssembler& m) {
  const double s = r.Uniform(0.12, 0.18), h = r.Uniform(0.35, 0.5);
  m.AddBox(V3(0, 0, 0.02), V3(s, s, 0.02));
  for (int i = 0; i < 4; ++i) m.AddBox(V3((i & 1 ? 1 : -1) * s, (i & 2 ? 1 : -1) * s, h / 2), V3(0.01, 0.01, h / 2));
  m.AddBox(V3(0, 0, h / 2), V3(s * 0.9, s * 0.9, h / 2 - 0.02));
  m.AddFrustum(V3(0, 0, h), V3(0, 0, h + s), s * 1.5, 0.0, 4);
  m.AddTorus(V3(0, 0, h + s + 0.05), V3::UnitX(), 0.04, 0.01, 12, 6);
}

// ---- vehicles ----

// Two stacked wings joined by struts, a propeller at the nose.
void Biplane(Rng& r, MeshAssembler& m) {
  const double len = r.Uniform(2.4, 3.0), span = r.Uniform(2.4, 3.0), gap = r.Uniform(0.5, 0.7);
  m.AddEllipsoid(V3::Zero(), V3(0.22, 0.22, len / 2), RotY(kPi / 2), 10, 18);
  for (double z : {-0.1, gap}) m.AddBox(V3(len * 0.15, 0, z), V3(0.3, span / 2, 0.025));
  for (int s = -1; s <= 1; s += 2) {
    for (double x : {len * 0.05, len * 0.25}) m.AddBox(V3(x, s * span * 0.35, gap / 2 - 0.05), V3(0.02, 0.02, gap / 2));
  }
  m.AddBox(V3(len / 2 + 0.05, 0, 0), V3(0.02, 0.05, 0.4));
  m.AddBox(V3(-len / 2 + 0.2, 0, 0.25), V3(0.18, 0.02, 0.25));
  m.AddBox(V3(-len / 2 + 0.2, 0, 0.05), V3(0.15, 0.45, 0.02));
}

// A slender body, very long straight wings, a T-tail and no engines.
void Glider(Rng& r, MeshAssembler& m) {
  const double len = r.Uniform(2.4, 3.0), span = r.Uniform(5.0, 6.5);
  m.AddEllipsoid(V3::Zero(), V3(0.14, 0.14, len / 2), RotY(kPi / 2), 10, 18);
  m.AddBox(V3(len * 0.05, 0, 0.1), V3(0.18, span / 2, 0.015));
  const double fin = r.Uniform(0.45, 0.6);
  m.AddBox(V3(-len / 2 + 0.15, 0, fin / 2), V3(0.15, 0.015, fin / 2));
  m.AddBox(V3(-len / 2 + 0.15, 0, fin), V3(0.1, 0.4, 0.015));
}

// A cabin bubble, a tail boom with a small rotor, skids and a main rotor on a mast.
void Helicopter(Rng& r, MeshAssembler& m) {
  const double body = r.Uniform(0.5, 0.7), boom = r.Uniform(1.2, 1.6), blade = r.Uniform(1.4, 1.9);
  m.AddEllipsoid(V3(0, 0, 0.6), V3(body, body * 0.6, body * 0.7));
  m.AddFrustum(V3(-body * 0.8, 0, 0.7), V3(-body - boom, 0, 0.8), 0.12, 0.05, 12);
  m.AddBox(V3(-body - boom, 0, 0.95), V3(0.05, 0.02, 0.2));
  m.AddFrustum(V3(0, 0, 0.6 + body * 0.7), V3(0, 0, 0.9 + body * 0.7), 0.04, 0.04, 8);
  const int blades = static_cast<int>(r.UniformInt(2, 4));
  for (int b = 0; b < blades; ++b) {
    m.AddBox(V3(0, 0, 0.9 + body * 0.7), V3(blade, 0.06, 0.01), RotZ(kPi * b / blades));
  }
  for (int s = -1; s <= 1; s += 2) {
    m.AddFrustum(V3(-body, s * body * 0.5, 0.03), V3(body, s * body * 0.5, 0.03), 0.025, 0.025, 8);
    m.AddFrustum(V3(0, s * body * 0.5, 0.03), V3(0, s * body * 0.4, 0.35), 0.02, 0.02, 6);
  }
}

// A swept-wing jet with engines under the wings and a T-tail.
void Jet(Rng& r, MeshAssembler& m) {
  const double len = r.Uniform(4.0, 5.0), span = r.Uniform(3.0, 3.8), sweep = r.Uniform(0.5, 0.7);
  m.AddEllipsoid(V3::Zero(), V3(0.3, 0.3, len / 2), RotY(kPi / 2), 10, 20);
  for (int s = -1; s <= 1; s += 2) {
    const Eigen::Matrix3d rot = RotZ(s * sweep);
    m.AddBox(rot * V3(0, s * span / 2, 0), V3(0.5, span / 2, 0.03), rot);
    m.AddFrustum(V3(0.6, s * span * 0.3, -0.3), V3(-0.2, s * span * 0.3, -0.3), 0.16, 0.13, 14);
  }
  m.AddBox(V3(-len / 2 + 0.3, 0, 0.45), V3(0.3, 0.03, 0.45));
  m.AddBox(V3(-len / 2 + 0.25, 0, 0.9), V3(0.2, 0.7, 0.025), RotZ(0.0));
}

// A cab and a long cargo box on three axles.
void Truck(Rng& r, MeshAssembler& m) {
  const double len = r.Uniform(5.0, 6.5), w = r.Uniform(2.0, 2.4), wheel = r.Uniform(0.45, 0.55);
  const double cab = r.Uniform(1.4, 1.8);
  m.AddBox(V3(len / 2 - cab / 2, 0, wheel + 0.9), V3(cab / 2, w / 2, 0.9));
  m.AddBox(V3(-cab / 2, 0, wheel + 1.3), V3((len - cab) / 2 - 0.1, w / 2, 1.3));
  m.AddBox(V3(0, 0, wheel), V3(len / 2, w / 2 - 0.2, 0.12));
  Wheels(m, {len / 2 - cab / 2, -len / 2 + 1.6, -len / 2 + 0.6}, w / 2, wheel, 0.3);
}

// A long tall box with a row of windows, four wheels.
void Bus(Rng& r, MeshAssembler& m) {
  const double len = r.Uniform(8.0, 11.0), w = r.Uniform(2.3, 2.6), h = r.Uniform(2.6, 3.2), wheel = 0.5;
  m.AddBox(V3(0, 0, wheel + h / 2), V3(len / 2, w / 2, h / 2));
  const int windows = static_cast<int>(r.UniformInt(6, 9));
  for (int k = 0; k < windows; ++k) {
    const double x = -len / 2 + len * (k + 0.5) / windows;
    for (int s = -1; s <= 1; s += 2) m.AddBox(V3(x, s * w / 2, wheel + h * 0.7), V3(len / windows * 0.35, 0.02, 0.3));
  }
  Wheels(m, {len / 2 - 2.0, -len / 2 + 2.2}, w / 2, wheel, 0.3);
}

// Two wheels in line, a frame, a seat, a tank and handlebars.
void Motorcycle(Rng& r, MeshAssembler& m) {
  const double base = r.Uniform(1.3, 1.6), wheel = r.Uniform(0.3, 0.36);
  for (int s = -1; s <= 1; s += 2) m.AddTorus(V3(s * base / 2, 0, wheel), V3::UnitY(), wheel - 0.06, 0.06, 20, 8);
  m.AddFrustum(V3(-base / 2, 0, wheel), V3(0.1, 0, wheel + 0.35), 0.04, 0.04, 8);
  m.AddFrustum(V3(base / 2, 0, wheel), V3(base / 2 - 0.2, 0, wheel + 0.6), 0.03, 0.03, 8);
  m.AddEllipsoid(V3(0.15, 0, wheel + 0.45), V3(0.28, 0.14, 0.12));
  m.AddBox(V3(-0.3, 0, wheel + 0.42), V3(0.25, 0.12, 0.05));
  m.AddFrustum(V3(base / 2 - 0.2, -0.35, wheel + 0.62), V3(base / 2 - 0.2, 0.35, wheel + 0.62), 0.02, 0.02, 8);
}

// A long carriage on two bogies of four wheels each, with a roof arc.
void TrainCar(Rng& r, MeshAssembler& m) {
  const double len = r.Uniform(10.0, 14.0), w = r.Uniform(2.6, 3.0), h = r.Uniform(2.4, 2.8);
  m.AddBox(V3(0, 0, 1.0 + h / 2), V3(len / 2, w / 2, h / 2));
  m.AddEllipsoid(V3(0, 0, 1.0 + h), V3(len / 2, w / 2, 0.3), Eigen::Matrix3d::Identity(), 6, 24);
  for (int s = -1; s <= 1; s += 2) {
    m.AddBox(V3(s * (len / 2 - 2.0), 0, 0.6), V3(1.2, w / 2 - 0.3, 0.2));
    Wheels(m, {s * (len / 2 - 2.0) - 0.8, s * (len / 2 - 2.0) + 0.8}, w / 2 - 0.35, 0.45, 0.12);
  }
}

// ---- containers ----

// A tapered cup on a saucer, no handle.
void Cup(Rng& r, MeshAssembler& m) {
  const double rad = r.Uniform(0.3, 0.4), h = r.Uniform(0.4, 0.6), wall = 0.03;
  m.AddFrustum(V3(0, 0, 0.05), V3(0, 0, 0.05 + h), rad * 0.65, rad, 28, false);
  m.AddFrustum(V3(0, 0, 0.05 + wall), V3(0, 0, 0.05 + h), rad * 0.65 - wall, rad - wall, 28, false);
  m.AddFrustum(V3(0, 0, 0.0), V3(0, 0, 0.05), rad * 1.5, rad * 1.6, 32, true);
}

// A tall jug with a pouring spout and a handle.
void Pitcher(Rng& r, MeshAssembler& m) {
  const double rad = r.Uniform(0.35, 0.45), h = r.Uniform(1.0, 1.4);
  m.AddFrustum(V3(0, 0, 0), V3(0, 0, h * 0.6), rad, rad * 1.1, 28, true);
  m.AddFrustum(V3(0, 0, h * 0.6), V3(0, 0, h), rad * 1.1, rad * 0.8, 28, false);
  m.AddFrustum(V3(rad * 0.7, 0, h * 0.85), V3(rad * 1.3, 0, h * 1.02), 0.1, 0.06, 12, false);
  m.AddTorusArc(V3(-rad * 1.05, 0, h * 0.55), V3::UnitX(), V3::UnitZ(), h * 0.28, 0.04, kPi / 2, 3 * kPi / 2);
}

// A round body with a spout, a handle, a lid and a knob.
void Teapot(Rng& r, MeshAssembler& m) {
  const double rad = r.Uniform(0.4, 0.55);
  m.AddEllipsoid(V3(0, 0, rad * 0.8), V3(rad, rad, rad * 0.8));
  m.AddFrustum(V3(rad * 0.8, 0, rad * 0.6), V3(rad * 1.6, 0, rad * 1.3), 0.1, 0.04, 12);
  m.AddTorusArc(V3(-rad * 1.0, 0, rad * 0.85), V3::UnitX(), V3::UnitZ(), rad * 0.4, 0.04, kPi / 2, 3 * kPi / 2);
  m.AddFrustum(V3(0, 0, rad * 1.5), V3(0, 0, rad * 1.6), rad * 0.5, rad * 0.4, 20);
  m.AddEllipsoid(V3(0, 0, rad * 1.7), V3::Constant(0.06), Eigen::Matrix3d::Identity(), 6, 8);
}

// A wide shallow bowl on a foot ring.
void Bowl(Rng& r, MeshAssembler& m) {
  const double rad = r.Uniform(0.5, 0.8), h = r.Uniform(0.25, 0.4);
  m.AddFrustum(V3(0, 0, 0.05), V3(0, 0, h), rad * 0.45, rad, 32, false);
  m.AddFrustum(V3(0, 0, 0.08), V3(0, 0, h), rad * 0.42, rad - 0.03, 32, false);
  m.AddFrustum(V3(0, 0, 0), V3(0, 0, 0.05), rad * 0.35, rad * 0.45, 24, true);
}

// A bottle with a long thin neck and a punt base ring.
void WineBottle(Rng& r, MeshAssembler& m) {
  const double rad = r.Uniform(0.18, 0.24), body = r.Uniform(1.0, 1.3), neck = r.Uniform(0.6, 0.8);
  m.AddFrustum(V3(0, 0, 0), V3(0, 0, body), rad, rad, 28);
  m.AddEllipsoid(V3(0, 0, body), V3(rad, rad, rad * 0.8), Eigen::Matrix3d::Identity(), 8, 20);
  m.AddFrustum(V3(0, 0, body + rad * 0.5), V3(0, 0, body + rad * 0.5 + neck), 0.06, 0.055, 14);
  m.AddTorus(V3(0, 0, body + rad * 0.5 + neck - 0.03), V3::UnitZ(), 0.06, 0.015, 14, 6);
}

// A vase: a bulb of stacked frustums narrowing to a flared lip.
void Vase(Rng& r, MeshAssembler& m) {
  const double rad = r.Uniform(0.3, 0.45), h = r.Uniform(1.0, 1.5);
  const double rs[] = {rad * 0.6, rad, rad * 1.1, rad * 0.8, rad * 0.35, rad * 0.55};
  for (int k = 0; k < 5; ++k) {
    m.AddFrustum(V3(0, 0, h * k / 5), V3(0, 0, h * (k + 1) / 5), rs[k], rs[k + 1], 28, k == 0);
  }
}

// A flat round flask with a short neck and a ring stand.
void Flask(Rng& r, MeshAssembler& m) {
  const double rad = r.Uniform(0.4, 0.55);
  m.AddEllipsoid(V3(0, 0, rad + 0.1), V3(rad, rad * 0.35, rad), Eigen::Matrix3d::Identity(), 12, 24);
  m.AddFrustum(V3(0, 0, 2 * rad + 0.05), V3(0, 0, 2 * rad + 0.35), 0.07, 0.06, 12);
  m.AddTorus(V3(0, 0, 0.06), V3::UnitZ(), rad * 0.3, 0.04, 16, 8);
}

// A wide short jar with a lid and a knob.
void Jar(Rng& r, MeshAssembler& m) {
  const double rad = r.Uniform(0.35, 0.5), h = r.Uniform(0.5, 0.8);
  m.AddFrustum(V3(0, 0, 0), V3(0, 0, h), rad, rad * 0.95, 28);
  m.AddFrustum(V3(0, 0, h), V3(0, 0, h + 0.08), rad * 1.02, rad * 1.02, 28);
  m.AddFrustum(V3(0, 0, h + 0.08), V3(0, 0, h + 0.14), rad * 0.3, rad * 0.25, 16);
}

// ---- plants ----

// A tall narrow cone of many thin tiers on a short trunk.
void Pine(Rng& r, MeshAssembler& m) {
  const double trunk = r.Uniform(0.3, 0.5), h = r.Uniform(2.0, 2.8);
  m.AddFrustum(V3(0, 0, 0), V3(0, 0, trunk), 0.08, 0.07, 12);
  const int tiers = static_cast<int>(r.UniformInt(6, 9));
  for (int k = 0; k < tiers; ++k) {
    const double z = trunk + (h - trunk) * k / tiers, rad = 0.55 * (1.0 - static_cast<double>(k) / tiers) + 0.05;
    m.AddFrustum(V3(0, 0, z), V3(0, 0, z + (h - trunk) / tiers * 1.6), rad, 0.0, 16);
  }
}

// A tall curved trunk with a crown of drooping fronds.
void Palm(Rng& r, MeshAssembler& m) {
  const double h = r.Uniform(2.2, 3.0), lean = r.Uniform(0.1, 0.3);
  V3 p(0, 0, 0);
  for (int k = 0; k < 5; ++k) {
    const V3 q(std::sin(lean * (k + 1) / 5) * h * 0.3, 0, h * (k + 1) / 5);
    m.AddFrustum(p, q, 0.1 - 0.01 * k, 0.09 - 0.01 * k, 10);
    p = q;
  }
  const int fronds = static_cast<int>(r.UniformInt(5, 8));
  for (int f = 0; f < fronds; ++f) {
    const double a = 2 * kPi * f / fronds;
    const Eigen::Matrix3d rot = RotZ(a) * RotY(0.5);
    m.AddBox(p + rot * V3(0.5, 0, 0), V3(0.5, 0.08, 0.01), rot);
  }
}

// A low mound of overlapping spheres, no trunk.
void Bush(Rng& r, MeshAssembler& m) {
  const int blobs = static_cast<int>(r.UniformInt(5, 8));
  for (int b = 0; b < blobs; ++b) {
    const double a = r.Uniform(0, 2 * kPi), d = r.Uniform(0.0, 0.5), s = r.Uniform(0.3, 0.5);
    m.AddEllipsoid(V3(std::cos(a) * d, std::sin(a) * d, s * 0.8), V3::Constant(s), Eigen::Matrix3d::Identity(), 8, 12);
  }
}

// A columnar cactus with two or three bent arms.
void Cactus(Rng& r, MeshAssembler& m) {
  const double h = r.Uniform(1.4, 2.0), rad = r.Uniform(0.14, 0.2);
  m.AddFrustum(V3(0, 0, 0), V3(0, 0, h), rad, rad, 16);
  m.AddEllipsoid(V3(0, 0, h), V3::Constant(rad), Eigen::Matrix3d::Identity(), 8, 12);
  const int arms = static_cast<int>(r.UniformInt(2, 3));
  for (int k = 0; k < arms; ++k) {
    const double a = 2 * kPi * k / arms + r.Uniform(-0.3, 0.3), z = h * r.Uniform(0.3, 0.6), out = r.Uniform(0.3, 0.45);
    const V3 dir(std::cos(a), std::sin(a), 0);
    m.AddFrustum(V3(0, 0, z), V3(0, 0, z) + dir * out, rad * 0.7, rad * 0.7, 12);
    m.AddFrustum(V3(0, 0, z) + dir * out, V3(0, 0, z + h * 0.3) + dir * out, rad * 0.7, rad * 0.7, 12);
    m.AddEllipsoid(V3(0, 0, z + h * 0.3) + dir * out, V3::Constant(rad * 0.7), Eigen::Matrix3d::Identity(), 6, 10);
  }
}

// A flat mushroom: a stem and a wide domed cap.
void Mushroom(Rng& r, MeshAssembler& m) {
  const double h = r.Uniform(0.5, 0.8), cap = r.Uniform(0.4, 0.6);
  m.AddFrustum(V3(0, 0, 0), V3(0, 0, h), 0.1, 0.08, 12);
  m.AddEllipsoid(V3(0, 0, h), V3(cap, cap, cap * 0.45), Eigen::Matrix3d::Identity(), 10, 20);
}

// A flower: a thin stem, two leaves and a ring of petals round a centre.
void Flower(Rng& r, MeshAssembler& m) {
  const double h = r.Uniform(0.8, 1.2);
  m.AddFrustum(V3(0, 0, 0), V3(0, 0, h), 0.02, 0.015, 8);
  for (int s = -1; s <= 1; s += 2) m.AddEllipsoid(V3(s * 0.12, 0, h * 0.35), V3(0.14, 0.04, 0.01), RotY(s * 0.6));
  const int petals = static_cast<int>(r.UniformInt(5, 8));
  for (int p = 0; p < petals; ++p) {
    const double a = 2 * kPi * p / petals;
    m.AddEllipsoid(V3(std::cos(a) * 0.12, std::sin(a) * 0.12, h), V3(0.1, 0.04, 0.015), RotZ(a) * RotX(0.2), 6, 10);
  }
  m.AddEllipsoid(V3(0, 0, h), V3(0.06, 0.06, 0.04), Eigen::Matrix3d::Identity(), 6, 10);
}

}  // namespace

const std::vector<ProceduralClassDef>& ProceduralVariantClasses() {
  static const std::vector<ProceduralClassDef> kVariants = {
      {"stool", "furniture", Stool},
      {"bench", "furniture", Bench},
      {"armchair", "furniture", Armchair},
      {"rocking_chair", "furniture", RockingChair},
      {"desk", "furniture", Desk},
      {"coffee_table", "furniture", CoffeeTable},
      {"bookshelf", "furniture", Bookshelf},
      {"bed", "furniture", Bed},
      {"floor_lamp", "furniture", FloorLamp},
      {"desk_lamp", "furniture", DeskLamp},
      {"pendant_lamp", "furniture", PendantLamp},
      {"lantern", "furniture", Lantern},
      {"biplane", "vehicle", Biplane},
      {"glider", "vehicle", Glider},
      {"helicopter", "vehicle", Helicopter},
      {"jet", "vehicle", Jet},
      {"truck", "vehicle", Truck},
      {"bus", "vehicle", Bus},
      {"motorcycle", "vehicle", Motorcycle},
      {"train_car", "vehicle", TrainCar},
      {"cup", "container", Cup},
      {"pitcher", "container", Pitcher},
      {"teapot", "container", Teapot},
      {"bowl", "container", Bowl},
      {"wine_bottle", "container", WineBottle},
      {"vase", "container", Vase},
      {"flask", "container", Flask},
      {"jar", "container", Jar},
      {"pine", "plant", Pine},
      {"palm", "plant", Palm},
      {"bush", "plant", Bush},
      {"cactus", "plant", Cactus},
      {"mushroom", "plant", Mushroom},
      {"flower", "plant", Flower},
  };
  return kVariants;
}

}  // namespace shapedb::engine
