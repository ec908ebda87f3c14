// The Princeton Shape Benchmark's scoring of a distance matrix, exactly as defined in
// ../shared/data/psb/README.md: every model of a class with more than 2 members (and not
// named "-1") is a query; the other N - 1 models are ranked by distance, ties broken by
// lower index; C is the query's class size, so C - 1 models are relevant.
#pragma once

#include <string>
#include <vector>

#include "shapedb/classification.h"
#include "shapedb/status.h"

namespace shapedb::engine {

struct RetrievalScores {
  double nearest_neighbor = 0;  // 1 if the first result is relevant
  double first_tier = 0;        // relevant among the first C - 1, over C - 1
  double second_tier = 0;       // relevant among the first 2(C - 1), over C - 1
  double e_measure = 0;         // 2 / (1/P + 1/R) over the first 32 results (0 without hits)
  double dcg = 0;               // G_1 + sum_{i>=2} G_i / log2 i, over the ideal value
};

// Scores one ranked list: relevant[i] tells whether the result at rank i + 1 is in the
// query's class; class_size is C (the query included), at least 2.
[[nodiscard]] RetrievalScores ScoreRankedList(const std::vector<char>& relevant, int class_size);

struct ModelScores {
  std::string model;
  std::string class_name;
  RetrievalScores scores;
};

struct ClassScores {
  std::string class_name;
  int size = 0;
  RetrievalScores mean;
};

struct BenchmarkResult {
  std::vector<ModelScores> per_model;  // queries, in classification order
  std::vector<ClassScores> per_class;  // classes that had queries
  RetrievalScores micro;               // mean over queries
  RetrievalScores macro;               // mean over classes of the class means
};

// Evaluates an N by N row-major matrix of distances (entry i * N + j from model i to model j)
// whose order is cla.ModelOrder(); InvalidArgument if N does not match or a value is NaN/negative.
[[nodiscard]] Result<BenchmarkResult> EvaluateDistanceMatrix(const std::vector<float>& matrix,
                                                             const Classification& cla);

// Ranks the indices 0..n-1 except `query` by distance, ties by lower index.
[[nodiscard]] std::vector<int> RankByDistance(const float* distances, int n, int query);

}  // namespace shapedb::engine
