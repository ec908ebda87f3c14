// A procedural generator of classified shapes, so that shapedb's tests and demo need no
// outside data. Shapes are polygon soups of overlapping boxes, cylinders, cones, spheres
// and tori, like many real models; every parameter varies randomly within its class.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "shapedb/classification.h"
#include "shapedb/export.h"
#include "shapedb/mesh.h"

SHAPEDB_API_BEGIN
namespace shapedb {

struct ProceduralOptions {
  std::uint64_t seed = 42;    // the same seed gives bit-identical shapes on every platform
  int models_per_class = 8;   // models generated for each leaf class
  std::int64_t first_id = 1;  // model ids are first_id, first_id + 1, ... in class order
  bool random_pose = true;    // apply a random rotation, scale and translation per model
  // Leaf classes generated: the base eight (chair ... tree), then variants of their families
  // with parts of their own (stool, bench, ... , flower), up to ProceduralClassCount(). The
  // default set, 8 classes, is the tests' and the demo's.
  int classes = 8;
};

struct ProceduralModel {
  std::string id;          // model id as in a .cla file, e.g. "12"
  std::string class_name;  // its leaf class
  Mesh mesh;
};

struct ProceduralSet {
  Classification classification;  // hierarchical: leaf classes under a few parent classes
  std::vector<ProceduralModel> models;
};

// How many leaf classes the generator knows (42).
[[nodiscard]] int ProceduralClassCount();
// The first `count` leaf classes in generation order: by default the base eight, e.g.
// "chair", "airplane", "mug".
[[nodiscard]] std::vector<std::string> ProceduralClasses(int count = 8);

// One random shape of class_name; NotFound for an unknown class.
[[nodiscard]] Result<Mesh> GenerateShape(std::string_view class_name, std::uint64_t seed, bool random_pose = true);

// models_per_class shapes of every class with their classification.
[[nodiscard]] ProceduralSet GenerateProceduralSet(const ProceduralOptions& options = {});

// Writes the set in the benchmark's layout, dir/db/<id/100>/m<id>/m<id>.off, plus
// dir/procedural.cla; returns the classification written.
[[nodiscard]] Result<Classification> WriteProceduralSet(const std::string& dir, const ProceduralOptions& options = {});

}  // namespace shapedb
SHAPEDB_API_END
