// Distinction on every vertex (§4.1.4): a Gaussian-weighted mean of the scores of the sample
// points near it, sigma = 0.1 R; and the heat-map colours that show it.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "shapedb/descriptors.h"

namespace shapedb::engine {

// #V scores: for each vertex, sum_p D(p) w(p) / sum_p w(p), w = exp(-|p - v|^2 / (2 sigma^2)).
// A vertex far from every point (all weights underflow) takes its nearest point's score.
[[nodiscard]] std::vector<double> VertexDistinction(const Mesh& mesh, const PointMatrix& points,
                                                    const std::vector<float>& scores, double sigma);

// Heat-map colour of t in [0, 1]: blue (0), cyan, green, yellow, red (1).
[[nodiscard]] std::array<std::uint8_t, 3> HeatColor(double t);

// Per-vertex colours of scores stretched to the mesh's own range (min blue, max red).
[[nodiscard]] std::vector<std::array<std::uint8_t, 3>> HeatColors(const std::vector<double>& scores);

}  // namespace shapedb::engine
