// Writes a procedural collection in the benchmark's layout (dir/db/<id/100>/m<id>/m<id>.off and
// dir/procedural.cla): the collections of the growth benchmark (bench/run_growth.sh).
//
//   build/bench/bench_generate --out DIR [--classes 32] [--per-class 16] [--seed 17]
#include <cstdio>
#include <cstdlib>
#include <string>

#include "bench/bench_util.h"
#include "shapedb/shapedb.h"

int main(int argc, char** argv) {
  std::string out;
  shapedb::ProceduralOptions o;
  o.classes = 32;
  o.models_per_class = 16;
  o.seed = 17;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--out") out = argv[i + 1];
    if (a == "--classes") o.classes = std::atoi(argv[i + 1]);
    if (a == "--per-class") o.models_per_class = std::atoi(argv[i + 1]);
    if (a == "--seed") o.seed = std::strtoull(argv[i + 1], nullptr, 10);
  }
  if (out.empty() || o.classes < 1 || o.classes > shapedb::ProceduralClassCount() || o.models_per_class < 1) {
    std::fprintf(stderr, "usage: bench_generate --out DIR [--classes 1..%d] [--per-class N] [--seed S]\n",
                 shapedb::ProceduralClassCount());
    return 2;
  }
  const auto cla = shapedb::WriteProceduralSet(out, o);
  if (!cla.ok()) return shapedb::bench::Fail(cla.status());
  std::printf("%s: %d classes x %d models\n", out.c_str(), o.classes, o.models_per_class);
  return 0;
}
