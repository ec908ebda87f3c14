#include "engine/eval/precision_recall.h"

#include <algorithm>
#include <cstdio>

#include "engine/common/xml.h"
#include "engine/eval/benchmark.h"

namespace shapedb {

using engine::RankByDistance;

Result<PrCurve> PrecisionRecall(const std::vector<float>& matrix, const Classification& cla, const std::string& label,
                                bool macro, int levels) {
  const std::vector<std::string> models = cla.ModelOrder();
  const auto n = static_cast<int>(models.size());
  if (matrix.size() != static_cast<std::size_t>(n) * static_cast<std::size_t>(n)) {
    return Status::InvalidArgument("distance matrix size does not match the classification's " + std::to_string(n) +
                                   " models");
  }
  std::vector<int> class_of;
  for (std::size_t c = 0; c < cla.classes.size(); ++c) {
    for (std::size_t k = 0; k < cla.classes[c].models.size(); ++k) class_of.push_back(static_cast<int>(c));
  }
  PrCurve curve;
  curve.label = label;
  for (int l = 1; l <= levels; ++l) curve.recall.push_back(static_cast<double>(l) / levels);
  std::vector<std::vector<double>> class_sum(cla.classes.size(),
                                             std::vector<double>(static_cast<std::size_t>(levels), 0.0));
  std::vector<int> class_queries(cla.classes.size(), 0);
  std::vector<double> sum(static_cast<std::size_t>(levels), 0.0);
  int queries = 0;
  for (int q = 0; q < n; ++q) {
    const auto c = static_cast<std::size_t>(class_of[static_cast<std::size_t>(q)]);
    const int size = static_cast<int>(cla.classes[c].models.size());
    if (size <= 2 || cla.classes[c].name == "-1") continue;
    const int relevant = size - 1;
    const std::vector<int> order =
        RankByDistance(matrix.data() + static_cast<std::size_t>(q) * static_cast<std::size_t>(n), n, q);
    std::vector<double> rec, prec;
    int hits = 0;
    for (std::size_t i = 0; i < order.size() && hits < relevant; ++i) {
      if (class_of[static_cast<std::size_t>(order[i])] != static_cast<int>(c)) continue;
      ++hits;
      rec.push_back(static_cast<double>(hits) / relevant);
      prec.push_back(static_cast<double>(hits) / static_cast<double>(i + 1));
    }
    for (int l = 0; l < levels; ++l) {
      const double r = curve.recall[static_cast<std::size_t>(l)];
      double p = prec.front();
      if (r >= rec.back()) {
        p = prec.back();
      } else if (r > rec.front()) {
        const auto hi = static_cast<std::size_t>(std::lower_bound(rec.begin(), rec.end(), r) - rec.begin());
        const double t = (r - rec[hi - 1]) / (rec[hi] - rec[hi - 1]);
        p = prec[hi - 1] + t * (prec[hi] - prec[hi - 1]);
      }
      sum[static_cast<std::size_t>(l)] += p;
      class_sum[c][static_cast<std::size_t>(l)] += p;
    }
    ++queries;
    ++class_queries[c];
  }
  if (queries == 0) return Status::InvalidArgument("no class has more than 2 models");
  curve.precision.assign(static_cast<std::size_t>(levels), 0.0);
  if (!macro) {
    for (int l = 0; l < levels; ++l)
      curve.precision[static_cast<std::size_t>(l)] = sum[static_cast<std::size_t>(l)] / queries;
    return curve;
  }
  int classes = 0;
  for (std::size_t c = 0; c < cla.classes.size(); ++c) {
    if (class_queries[c] == 0) continue;
    ++classes;
    for (int l = 0; l < levels; ++l) {
      curve.precision[static_cast<std::size_t>(l)] += class_sum[c][static_cast<std::size_t>(l)] / class_queries[c];
    }
  }
  for (double& p : curve.precision) p /= classes;
  return curve;
}

std::string PrCurvesCsv(const std::vector<PrCurve>& curves) {
  std::string s = "recall";
  for (const PrCurve& c : curves) s += "," + c.label;
  s += "\n";
  if (curves.empty()) return s;
  char buf[64];
  for (std::size_t i = 0; i < curves.front().recall.size(); ++i) {
    std::snprintf(buf, sizeof buf, "%.4f", curves.front().recall[i]);
    s += buf;
    for (const PrCurve& c : curves) {
      std::snprintf(buf, sizeof buf, ",%.6f", c.precision[i]);
      s += buf;
    }
    s += "\n";
  }
  return s;
}

std::string PrCurvesSvg(const std::vector<PrCurve>& curves, const std::string& title) {
  constexpr int kW = 640, kH = 480, kLeft = 70, kRight = 180, kTop = 40, kBottom = 60;
  constexpr int kPlotW = kW - kLeft - kRight, kPlotH = kH - kTop - kBottom;
  static constexpr const char* kColors[] = {"#d62728", "#1f77b4", "#2ca02c", "#ff7f0e", "#9467bd",
                                            "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf"};
  const auto x = [&](double r) { return kLeft + r * kPlotW; };
  const auto y = [&](double p) { return kTop + (1 - p) * kPlotH; };
  char buf[256];
  std::string s = "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n";
  std::snprintf(buf, sizeof buf,
                "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"%d\" height=\"%d\" viewBox=\"0 0 %d %d\">\n", kW, kH,
                kW, kH);
  s += buf;
  s += "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  const std::string escaped = engine::XmlEscape(title);
  std::snprintf(buf, sizeof buf,
                "<text x=\"%d\" y=\"24\" font-family=\"sans-serif\" font-size=\"16\" text-anchor=\"middle\">",
                kLeft + kPlotW / 2);
  s += buf + escaped + "</text>\n";
  // Grid and ticks every 0.1.
  for (int i = 0; i <= 10; ++i) {
    const double v = i / 10.0;
    std::snprintf(buf, sizeof buf,
                  "<line x1=\"%.1f\" y1=\"%d\" x2=\"%.1f\" y2=\"%d\" stroke=\"#e0e0e0\"/>\n"
                  "<line x1=\"%d\" y1=\"%.1f\" x2=\"%d\" y2=\"%.1f\" stroke=\"#e0e0e0\"/>\n",
                  x(v), kTop, x(v), kTop + kPlotH, kLeft, y(v), kLeft + kPlotW, y(v));
    s += buf;
    std::snprintf(
        buf, sizeof buf,
        "<text x=\"%.1f\" y=\"%d\" font-family=\"sans-serif\" font-size=\"11\" text-anchor=\"middle\">%.1f</text>\n"
        "<text x=\"%d\" y=\"%.1f\" font-family=\"sans-serif\" font-size=\"11\" text-anchor=\"end\">%.1f</text>\n",
        x(v), kTop + kPlotH + 16, v, kLeft - 6, y(v) + 4, v);
    s += buf;
  }
  std::snprintf(buf, sizeof buf,
                "<rect x=\"%d\" y=\"%d\" width=\"%d\" height=\"%d\" fill=\"none\" stroke=\"black\"/>\n", kLeft, kTop,
                kPlotW, kPlotH);
  s += buf;
  std::snprintf(
      buf, sizeof buf,
      "<text x=\"%d\" y=\"%d\" font-family=\"sans-serif\" font-size=\"13\" text-anchor=\"middle\">Recall</text>\n",
      kLeft + kPlotW / 2, kH - 20);
  s += buf;
  std::snprintf(buf, sizeof buf,
                "<text x=\"18\" y=\"%d\" font-family=\"sans-serif\" font-size=\"13\" text-anchor=\"middle\" "
                "transform=\"rotate(-90 18 %d)\">Precision</text>\n",
                kTop + kPlotH / 2, kTop + kPlotH / 2);
  s += buf;
  for (std::size_t c = 0; c < curves.size(); ++c) {
    const char* color = kColors[c % 10];
    s += "<polyline fill=\"none\" stroke-width=\"2\" stroke=\"" + std::string(color) + "\" points=\"";
    for (std::size_t i = 0; i < curves[c].recall.size(); ++i) {
      std::snprintf(buf, sizeof buf, "%s%.1f,%.1f", i ? " " : "", x(curves[c].recall[i]), y(curves[c].precision[i]));
      s += buf;
    }
    s += "\"/>\n";
    const int ly = kTop + 10 + static_cast<int>(c) * 20;
    std::snprintf(buf, sizeof buf,
                  "<line x1=\"%d\" y1=\"%d\" x2=\"%d\" y2=\"%d\" stroke=\"%s\" stroke-width=\"3\"/>\n"
                  "<text x=\"%d\" y=\"%d\" font-family=\"sans-serif\" font-size=\"12\">",
                  kLeft + kPlotW + 12, ly, kLeft + kPlotW + 36, ly, color, kLeft + kPlotW + 42, ly + 4);
    s += buf;
    s += engine::XmlEscape(curves[c].label);
    s += "</text>\n";
  }
  s += "</svg>\n";
  return s;
}

}  // namespace shapedb
