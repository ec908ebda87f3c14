#include "api/shard_exchange.h"

namespace shapedb {

void PutFeatures(ByteWriter* w, const engine::PdsFeatures& f) {
  PutMatrix(w, f.positions);
  PutMatrix(w, f.normals);
  PutMatrix(w, f.descriptors);
  w->Put<std::uint64_t>(f.rtd.size());
  for (const engine::RankToDifference& r : f.rtd) {
    w->PutVector(r.ranks());
    w->PutVector(r.distances());
    w->Put<int>(r.others());
  }
  w->PutVector(f.source_index);
  w->PutVector(f.distinction);
  w->Put(f.ravg);
  w->Put(f.mean_chord);
  w->Put(f.center.x());
  w->Put(f.center.y());
  w->Put(f.center.z());
}

Status GetFeatures(ByteReader* r, engine::PdsFeatures* f) {
  SHAPEDB_RETURN_IF_ERROR(GetMatrix(r, &f->positions));
  SHAPEDB_RETURN_IF_ERROR(GetMatrix(r, &f->normals));
  SHAPEDB_RETURN_IF_ERROR(GetMatrix(r, &f->descriptors));
  std::uint64_t n = 0;
  SHAPEDB_RETURN_IF_ERROR(r->Get(&n));
  for (std::uint64_t i = 0; i < n; ++i) {
    std::vector<int> ranks;
    std::vector<float> distances;
    int others = 0;
    SHAPEDB_RETURN_IF_ERROR(r->GetVector(&ranks));
    SHAPEDB_RETURN_IF_ERROR(r->GetVector(&distances));
    SHAPEDB_RETURN_IF_ERROR(r->Get(&others));
    f->rtd.emplace_back(std::move(ranks), std::move(distances), others);
  }
  SHAPEDB_RETURN_IF_ERROR(r->GetVector(&f->source_index));
  SHAPEDB_RETURN_IF_ERROR(r->GetVector(&f->distinction));
  SHAPEDB_RETURN_IF_ERROR(r->Get(&f->ravg));
  SHAPEDB_RETURN_IF_ERROR(r->Get(&f->mean_chord));
  for (int i = 0; i < 3; ++i) SHAPEDB_RETURN_IF_ERROR(r->Get(&f->center[i]));
  f->Finish();
  return Status::OK();
}

}  // namespace shapedb
