// Precision-recall curves of a distance matrix (declared in shapedb/eval.h): for every query,
// precision at each recall k / (C - 1) where its k-th relevant model appears, linearly
// interpolated at fixed recall levels and averaged over queries (micro) or class means (macro).
#pragma once

#include "shapedb/eval.h"

namespace shapedb::engine {

using ::shapedb::PrCurve;
using ::shapedb::PrCurvesCsv;
using ::shapedb::PrCurvesSvg;
using ::shapedb::PrecisionRecall;

}  // namespace shapedb::engine
