// The classes of the procedural generator beyond the base eight (procedural.cc), in the fixed
// order that ProceduralOptions::classes takes them.
#pragma once

#include <vector>

#include "engine/common/random.h"
#include "engine/generator/primitives.h"

namespace shapedb::engine {

struct ProceduralClassDef {
  const char* name;
  const char* parent;  // "" for a top-level class
  void (*build)(Rng&, MeshAssembler&);
};

[[nodiscard]] const std::vector<ProceduralClassDef>& ProceduralVariantClasses();

}  // namespace shapedb::engine
