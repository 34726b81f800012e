#include "tools/load/report.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "nlohmann/json.hpp"

namespace forklane::load {

std::string ReportJson(const std::map<std::string, double>& scalars, const std::vector<Measure>& measures,
                       const std::vector<ServiceUsage>& services, const std::string& extra_json) {
  nlohmann::ordered_json j = nlohmann::ordered_json::object();
  for (const auto& [k, v] : scalars) j[k] = std::isfinite(v) ? nlohmann::ordered_json(v) : nlohmann::ordered_json();
  for (const Measure& m : measures) {
    j[m.key + "_count"] = m.summary.count;
    j[m.key + "_p50_ms"] = m.summary.p50_ms;
    j[m.key + "_p90_ms"] = m.summary.p90_ms;
    j[m.key + "_p99_ms"] = m.summary.p99_ms;
    j[m.key + "_max_ms"] = m.summary.max_ms;
    j[m.key + "_mean_ms"] = m.summary.mean_ms;
  }
  nlohmann::ordered_json s = nlohmann::ordered_json::object();
  for (const ServiceUsage& u : services) {
    s[u.name] = {{"pid", u.pid},
                 {"cpu_cores_peak", u.cpu_cores_peak},
                 {"cpu_cores_mean", u.cpu_cores_mean},
                 {"rss_mb_peak", u.rss_mb_peak},
                 {"rss_mb_first", u.rss_mb_first},
                 {"rss_mb_last", u.rss_mb_last}};
    if (u.rss_mb_at_mark) s[u.name]["rss_mb_at_mark"] = *u.rss_mb_at_mark;
    if (u.rss_growth_after_mark_pct) s[u.name]["rss_growth_after_mark_pct"] = *u.rss_growth_after_mark_pct;
  }
  j["services"] = s;
  if (!extra_json.empty()) {
    const nlohmann::ordered_json extra = nlohmann::ordered_json::parse(extra_json, nullptr, false);
    if (extra.is_object()) {
      for (const auto& [k, v] : extra.items()) j[k] = v;
    }
  }
  return j.dump(2) + "\n";
}

namespace {

std::string Escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '&': out += "&amp;"; break;
      default: out += c;
    }
  }
  return out;
}

struct Bin {
  double p50 = 0, p99 = 0;
  bool any = false;
};

std::vector<Bin> Bins(const std::vector<LatencySample>& samples, double duration_s, int bins) {
  std::vector<std::vector<float>> in(static_cast<size_t>(bins));
  for (const LatencySample& s : samples) {
    int b = static_cast<int>(std::floor(s.at_s / duration_s * bins));
    b = std::clamp(b, 0, bins - 1);
    in[static_cast<size_t>(b)].push_back(s.ms);
  }
  std::vector<Bin> out(static_cast<size_t>(bins));
  for (size_t i = 0; i < in.size(); ++i) {
    if (in[i].empty()) continue;
    const LatencySummary s = Summarize(std::move(in[i]));
    out[i] = {s.p50_ms, s.p99_ms, true};
  }
  return out;
}

}  // namespace

std::string ReportSvg(const std::string& title, const std::vector<Measure>& measures,
                      const std::vector<ServiceUsage>& services, double duration_s) {
  duration_s = std::max(duration_s, 1.0);
  const int width = 900, panel_h = 150, left = 70, right = 20, gap = 40, top = 50;
  const int plot_w = width - left - right;
  const int panels = static_cast<int>(measures.size()) + 1;
  const int table_h = 30 + 18 * static_cast<int>(measures.size() + services.size()) + 40;
  const int height = top + panels * (panel_h + gap) + table_h;
  std::string svg = absl::StrFormat(
      "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"%d\" height=\"%d\" font-family=\"sans-serif\" "
      "font-size=\"12\">\n<rect width=\"100%%\" height=\"100%%\" fill=\"white\"/>\n"
      "<text x=\"%d\" y=\"24\" font-size=\"16\">%s</text>\n",
      width, height, left, Escape(title));
  const int bins = 60;
  int y0 = top;
  auto axes = [&](const std::string& label, const std::string& y_top, const std::string& y_bottom) {
    absl::StrAppendFormat(&svg,
                          "<rect x=\"%d\" y=\"%d\" width=\"%d\" height=\"%d\" fill=\"none\" stroke=\"#888\"/>\n"
                          "<text x=\"%d\" y=\"%d\">%s</text>\n"
                          "<text x=\"%d\" y=\"%d\" text-anchor=\"end\">%s</text>\n"
                          "<text x=\"%d\" y=\"%d\" text-anchor=\"end\">%s</text>\n"
                          "<text x=\"%d\" y=\"%d\" text-anchor=\"end\">%.0f s</text>\n",
                          left, y0, plot_w, panel_h, left, y0 - 6, Escape(label), left - 4, y0 + 10, y_top, left - 4,
                          y0 + panel_h, y_bottom, left + plot_w, y0 + panel_h + 14, duration_s);
  };
  for (const Measure& m : measures) {
    const std::vector<Bin> b = Bins(m.samples, duration_s, bins);
    double hi = 1.0;
    for (const Bin& x : b) hi = std::max(hi, x.p99);
    const double lo = 0.1;
    const double log_lo = std::log10(lo), log_hi = std::log10(hi * 1.5);
    auto y_of = [&](double ms) {
      const double v = std::log10(std::max(ms, lo));
      return y0 + panel_h - (v - log_lo) / (log_hi - log_lo) * panel_h;
    };
    axes(absl::StrFormat("%s: p50 (blue), p99 (red) per %.0f s, log scale; overall p50 %.1f, p99 %.1f, max %.1f ms (n=%d)",
                         m.title, duration_s / bins, m.summary.p50_ms, m.summary.p99_ms, m.summary.max_ms,
                         m.summary.count),
         absl::StrFormat("%.0f ms", hi * 1.5), "0.1 ms");
    for (const auto& [pick, color] : {std::pair{0, "#1f77b4"}, std::pair{1, "#d62728"}}) {
      std::string points;
      for (size_t i = 0; i < b.size(); ++i) {
        if (!b[i].any) continue;
        const double x = left + (static_cast<double>(i) + 0.5) / bins * plot_w;
        absl::StrAppendFormat(&points, "%.1f,%.1f ", x, y_of(pick == 0 ? b[i].p50 : b[i].p99));
      }
      absl::StrAppendFormat(&svg, "<polyline fill=\"none\" stroke=\"%s\" stroke-width=\"1.5\" points=\"%s\"/>\n",
                            color, points);
    }
    y0 += panel_h + gap;
  }
  // CPU of each service.
  double hi = 1.0;
  for (const ServiceUsage& u : services) {
    for (const auto& [t, c] : u.cpu_series) hi = std::max(hi, c);
  }
  axes("CPU, cores, per service (sampled each second)", absl::StrFormat("%.1f", hi), "0");
  const char* colors[] = {"#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2"};
  double t0 = 0;
  for (const ServiceUsage& u : services) {
    if (!u.cpu_series.empty()) t0 = t0 == 0 ? u.cpu_series.front().first : std::min(t0, u.cpu_series.front().first);
  }
  for (size_t i = 0; i < services.size(); ++i) {
    std::string points;
    for (const auto& [t, c] : services[i].cpu_series) {
      const double x = left + std::clamp((t - t0) / duration_s, 0.0, 1.0) * plot_w;
      absl::StrAppendFormat(&points, "%.1f,%.1f ", x, y0 + panel_h - c / hi * panel_h);
    }
    absl::StrAppendFormat(&svg,
                          "<polyline fill=\"none\" stroke=\"%s\" stroke-width=\"1.5\" points=\"%s\"/>\n"
                          "<text x=\"%d\" y=\"%d\" fill=\"%s\">%s</text>\n",
                          colors[i % 7], points, left + 8, y0 + 14 + 14 * static_cast<int>(i), colors[i % 7],
                          Escape(services[i].name));
  }
  y0 += panel_h + gap;
  absl::StrAppendFormat(&svg, "<text x=\"%d\" y=\"%d\" font-weight=\"bold\">%-24s p50 / p90 / p99 / max ms (count)</text>\n",
                        left, y0, "measure");
  for (const Measure& m : measures) {
    y0 += 18;
    absl::StrAppendFormat(&svg, "<text x=\"%d\" y=\"%d\">%s: %.1f / %.1f / %.1f / %.1f (%d)</text>\n", left, y0,
                          Escape(m.title), m.summary.p50_ms, m.summary.p90_ms, m.summary.p99_ms, m.summary.max_ms,
                          m.summary.count);
  }
  for (const ServiceUsage& u : services) {
    y0 += 18;
    absl::StrAppendFormat(&svg, "<text x=\"%d\" y=\"%d\">%s: CPU peak %.2f cores (mean %.2f), RSS peak %.0f MB</text>\n",
                          left, y0, Escape(u.name), u.cpu_cores_peak, u.cpu_cores_mean, u.rss_mb_peak);
  }
  svg += "</svg>\n";
  return svg;
}

}  // namespace forklane::load
