// The Princeton Shape Benchmark's scoring of a distance matrix, exactly as defined in
// $SHAPEDB_PSB/README.md: every model of a class with more than 2 members (and not
// named "-1") is a query; the other N - 1 models are ranked by distance, ties broken by
// lower index; C is the query's class size, so C - 1 models are relevant.
#pragma once

#include <string>
#include <vector>

#include "shapedb/eval.h"

namespace shapedb::engine {

using ::shapedb::BenchmarkResult;
using ::shapedb::ClassScores;
using ::shapedb::EvaluateDistanceMatrix;
using ::shapedb::ModelScores;
using ::shapedb::RetrievalScores;

// Scores one ranked list: relevant[i] tells whether the result at rank i + 1 is in the
// query's class; class_size is C (the query included), at least 2.
[[nodiscard]] RetrievalScores ScoreRankedList(const std::vector<char>& relevant, int class_size);

// Ranks the indices 0..n-1 except `query` by distance, ties by lower index.
[[nodiscard]] std::vector<int> RankByDistance(const float* distances, int n, int query);

}  // namespace shapedb::engine
