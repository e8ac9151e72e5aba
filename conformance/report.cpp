// results.json, the printed table, and the plain report folder (index.html). The full HTML report
// with golden images and plots is built from results.json alone (reports/, a later issue).
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <thread>

#include <sys/utsname.h>

#include <nlohmann/json.hpp>

#include "conformance/conformance.h"
#include "core/error.h"
#include "core/io/formats.h"
#include "core/io/text_reader.h"

namespace softmarch::conform {
namespace {

std::string cpu_model() {
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("model name", 0) == 0) {
      const auto c = line.find(':');
      if (c != std::string::npos) return line.substr(c + 2);
    }
  return "unknown";
}

std::string html_escape(const std::string& s) {
  std::string o;
  for (char c : s) {
    switch (c) {
      case '<': o += "&lt;"; break;
      case '>': o += "&gt;"; break;
      case '&': o += "&amp;"; break;
      case '"': o += "&quot;"; break;
      default: o += c;
    }
  }
  return o;
}

std::string num(double v) {
  std::ostringstream s;
  s << std::setprecision(3) << v;
  return s.str();
}

}  // namespace

std::string results_json(const RunSummary& s, const RunOptions& opts) {
  nlohmann::json j;
  j["softmarch"] = "0.1.0";
  j["suite"] = opts.suite;
  j["only"] = opts.only_text;
  utsname u{};
  uname(&u);
  j["machine"] = {{"cpu", cpu_model()}, {"threads", std::thread::hardware_concurrency()}, {"system", std::string(u.sysname) + " " + u.release}};
  nlohmann::json bs = nlohmann::json::array();
  for (const auto& row : Registry::instance().table())
    bs.push_back({{"capability", to_string(row.capability)}, {"name", row.backend}, {"role", to_string(row.role)},
                  {"description", row.description}, {"available", row.unavailable.empty()}, {"unavailable", row.unavailable}});
  j["backends"] = bs;
  j["summary"] = {{"pass", s.pass}, {"fail", s.fail}, {"skip", s.skip}, {"seconds", s.seconds}};
  nlohmann::json rs = nlohmann::json::array();
  for (const Result& r : s.results) {
    nlohmann::json x = {{"case", r.case_id}, {"backend", r.backend}, {"metric", r.metric}, {"status", to_string(r.status)},
                        {"seconds", r.seconds}, {"samples", r.samples}, {"seed", r.seed}, {"note", r.note},
                        {"tolerance_derivation", r.tolerance_derivation}};
    if (r.status != Status::Skip) {
      x["value"] = r.value;
      x["tolerance"] = r.tolerance;
    }
    rs.push_back(x);
  }
  j["results"] = rs;
  return j.dump(2) + "\n";
}

std::string results_table(const RunSummary& s) {
  std::size_t wc = 4, wb = 7, wm = 6;
  for (const Result& r : s.results) {
    wc = std::max(wc, r.case_id.size());
    wb = std::max(wb, r.backend.size());
    wm = std::max(wm, r.metric.size());
  }
  std::ostringstream o;
  o << std::left << std::setw(static_cast<int>(wc)) << "case" << "  " << std::setw(static_cast<int>(wb)) << "backend" << "  "
    << std::setw(static_cast<int>(wm)) << "metric" << "  " << std::right << std::setw(10) << "value" << "  " << std::setw(10)
    << "tolerance" << "  " << std::left << std::setw(6) << "result" << std::right << std::setw(9) << "time" << "\n";
  for (const Result& r : s.results) {
    o << std::left << std::setw(static_cast<int>(wc)) << r.case_id << "  " << std::setw(static_cast<int>(wb)) << r.backend << "  "
      << std::setw(static_cast<int>(wm)) << r.metric << "  " << std::right;
    if (r.status == Status::Skip) o << std::setw(10) << "-" << "  " << std::setw(10) << "-";
    else o << std::setw(10) << num(r.value) << "  " << std::setw(10) << num(r.tolerance);
    o << "  " << std::left << std::setw(6) << to_string(r.status) << std::right << std::setw(8) << std::fixed
      << std::setprecision(3) << r.seconds << "s" << std::defaultfloat;
    if (r.status != Status::Pass && !r.note.empty()) o << "  " << r.note;
    o << "\n";
  }
  o << s.pass << " passed, " << s.fail << " failed, " << s.skip << " skipped\n";
  return o.str();
}

void write_report(const std::string& dir, const RunSummary& s, const RunOptions& opts) {
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir)) throw InputError(dir, 0, "cannot create the report folder");
  io::write_file_atomic((fs::path(dir) / "results.json").string(), results_json(s, opts));
  std::ostringstream h;
  h << "<!doctype html>\n<html><head><meta charset=\"utf-8\"><title>softmarch conformance</title>\n"
    << "<style>body{font-family:sans-serif;margin:2em}table{border-collapse:collapse}td,th{padding:2px 8px;"
       "border-bottom:1px solid #ddd;text-align:left}.PASS{color:#080}.FAIL{color:#c00;font-weight:bold}.SKIP{color:#888}"
       "td.n{text-align:right;font-family:monospace}</style></head><body>\n"
    << "<h1>softmarch conformance — suite " << html_escape(opts.suite) << "</h1>\n<p>" << s.pass << " passed, " << s.fail
    << " failed, " << s.skip << " skipped in " << num(s.seconds) << " s. Data: <a href=\"results.json\">results.json</a>.</p>\n"
    << "<table><tr><th>case</th><th>backend</th><th>metric</th><th>value</th><th>tolerance</th><th>result</th><th>time (s)</th>"
       "<th>derivation of the tolerance / note</th></tr>\n";
  for (const Result& r : s.results) {
    h << "<tr><td>" << html_escape(r.case_id) << "</td><td>" << html_escape(r.backend) << "</td><td>" << html_escape(r.metric)
      << "</td><td class=n>" << (r.status == Status::Skip ? "-" : num(r.value)) << "</td><td class=n>"
      << (r.status == Status::Skip ? "-" : num(r.tolerance)) << "</td><td class=" << to_string(r.status) << ">"
      << to_string(r.status) << "</td><td class=n>" << num(r.seconds) << "</td><td>" << html_escape(r.tolerance_derivation)
      << (r.note.empty() ? "" : "<br><small>" + html_escape(r.note) + "</small>") << "</td></tr>\n";
  }
  h << "</table></body></html>\n";
  io::write_file_atomic((fs::path(dir) / "index.html").string(), h.str());
}

}  // namespace softmarch::conform
