// softmarch — the command-line program. Exit codes: 0 success, 1 a conformance or comparison
// failure, 2 bad input or usage (with a message saying what and where).
#include <unistd.h>

#include <cstring>
#include <iostream>
#include <map>
#include <regex>
#include <string>
#include <vector>

#include "apps/commands.h"
#include "conformance/conformance.h"
#include "core/error.h"
#include "core/io/formats.h"
#include "oracles/bullet/bullet.h"
#include "oracles/cgal/cgal.h"
#include "oracles/embree/embree.h"
#include "oracles/openvdb/level_set.h"
#include "oracles/osmesa/osmesa.h"

namespace {

using softmarch::UsageError;

const char* kMainHelp = R"(softmarch — validated reference, optimized twins and oracles for SDF sphere tracing,
XPBD soft bodies and incremental Delaunay tetrahedralization.

usage: softmarch <command> [options]      softmarch <command> --help

commands:
  conform    run the conformance suite: every case on every backend, a table and a report
  render     sphere-trace a scene to PNG (and PFM depth)
  simulate   step the soft bodies of a scene, write diagnostics
  tetra      closed surface mesh -> tetrahedral mesh
  delaunay   points -> Delaunay tetrahedralization (TetGen .ele)
  diff       compare two images or depth maps, write a heat map
  bench      run the benchmarks (run time against error)              [not built yet]
  report     build the HTML report from results.json                  [not built yet]

  --version  print the versions of softmarch and of the oracle libraries (CGAL, Embree, Bullet, OpenVDB, OSMesa)
  --help     this text

exit codes: 0 success, 1 a conformance or comparison failure, 2 bad input or usage.
)";

const char* kConformHelp = R"(usage: softmarch conform [--suite quick|full] [--only REGEX] [--impl LIST]
                        [--json FILE] [--report DIR] [--cases DIR] [--list]

Runs every conformance case (JSON files under fixtures/conformance/) on every registered backend
of its capability, compares each metric with the case's tolerance for that backend, and prints a
table: case, backend, metric, value, tolerance, PASS/FAIL/SKIP, time. SKIP always says why (a
backend that cannot run here, a shape it does not support, or a case whose truth is that backend).

  --suite quick|full  which cases and how many samples (default quick: seconds; full: minutes)
  --only REGEX        run only the cases whose id matches (ECMAScript regex, searched)
  --impl LIST         comma-separated backends (default: all), e.g. reference,cgal
  --json FILE         also write results.json to FILE
  --report DIR        the report folder: results.json and index.html (default: )"
#ifdef SOFTMARCH_DEFAULT_REPORT
    SOFTMARCH_DEFAULT_REPORT
#endif
    R"()
  --cases DIR         where the case files are (default: the source tree's fixtures/conformance)
  --list              list the backends (capability x backend table) and the cases, run nothing
  --update-goldens    rewrite the golden images of the render cases (those --only selects) from
                      the osmesa backend into fixtures/golden, and run nothing else

exit codes: 0 all run cases passed (skips allowed), 1 a case failed, 2 bad input or usage.
)";

struct Planned {
  const char* usage;
  const char* what;
  const char* issue;
};

const std::map<std::string, Planned> kPlanned = {
    {"bench", {"softmarch bench [--only REGEX]", "Runs the Google Benchmark programs and the run-time-vs-error sweeps.", "benchmarks"}},
    {"report", {"softmarch report RESULTS.json -o DIR", "Builds the HTML report (golden images, plots) from results.json.", "report"}},
};

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : s) {
    if (c == sep) {
      if (!cur.empty()) out.push_back(cur);
      cur.clear();
    } else {
      cur += c;
    }
  }
  if (!cur.empty()) out.push_back(cur);
  return out;
}

int cmd_conform(const std::vector<std::string>& args) {
  namespace sc = softmarch::conform;
  sc::RunOptions opts;
  std::string json_file, report_dir, cases_dir;
#ifdef SOFTMARCH_DEFAULT_REPORT
  report_dir = SOFTMARCH_DEFAULT_REPORT;
#endif
#ifdef SOFTMARCH_DEFAULT_CASES
  cases_dir = SOFTMARCH_DEFAULT_CASES;
#endif
  bool list = false, update_goldens = false;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= args.size()) throw UsageError(a + " needs a value (see softmarch conform --help)");
      return args[++i];
    };
    if (a == "--help" || a == "-h") {
      std::cout << kConformHelp;
      return 0;
    } else if (a == "--suite") {
      opts.suite = value();
      if (opts.suite != "quick" && opts.suite != "full") throw UsageError("--suite: expected quick or full, got '" + opts.suite + "'");
    } else if (a == "--only") {
      opts.only_text = value();
      try {
        opts.only = std::regex(opts.only_text, std::regex::ECMAScript);
      } catch (const std::regex_error& e) {
        throw UsageError("--only: bad regular expression '" + opts.only_text + "': " + e.what());
      }
    } else if (a == "--impl") {
      opts.impls = split(value(), ',');
      if (opts.impls.empty()) throw UsageError("--impl: expected a comma-separated list of backends");
    } else if (a == "--json") {
      json_file = value();
    } else if (a == "--report") {
      report_dir = value();
    } else if (a == "--cases") {
      cases_dir = value();
    } else if (a == "--list") {
      list = true;
    } else if (a == "--update-goldens") {
      update_goldens = true;
    } else {
      throw UsageError("conform: unknown option '" + a + "' (see softmarch conform --help)");
    }
  }
  if (cases_dir.empty()) throw UsageError("conform: --cases DIR is required (this build has no default)");
  sc::register_all_backends();
  const std::vector<sc::Case> cases = sc::load_cases(cases_dir);
  if (list) {
    std::cout << "capability  backend     role       available  description\n";
    for (const auto& row : softmarch::Registry::instance().table())
      std::cout << softmarch::to_string(row.capability) << "         " << row.backend
                << std::string(row.backend.size() < 12 ? 12 - row.backend.size() : 1, ' ') << softmarch::to_string(row.role)
                << std::string(11 - std::strlen(softmarch::to_string(row.role)), ' ') << (row.unavailable.empty() ? "yes" : "no ")
                << "        " << row.description << (row.unavailable.empty() ? "" : " (" + row.unavailable + ")") << "\n";
    std::cout << "\n" << cases.size() << " cases:\n";
    for (const auto& c : cases) {
      std::string suites;
      for (const auto& s : c.suites) suites += (suites.empty() ? "" : ",") + s;
      std::cout << "  " << c.id << "  [" << suites << "]  " << sc::to_string(c.metric) << "\n";
    }
    return 0;
  }
  if (update_goldens) {
    std::vector<sc::Case> chosen;
    for (const auto& c : cases)
      if (!opts.only || std::regex_search(c.id, *opts.only)) chosen.push_back(c);
    const auto names = sc::update_goldens(chosen, sc::default_golden_dir());
    for (const auto& n : names) std::cout << "golden " << sc::default_golden_dir() << "/" << n << ".{png,pfm,json}\n";
    std::cout << names.size() << " golden images written from the osmesa backend\n";
    return 0;
  }
  opts.progress = isatty(STDERR_FILENO) != 0;
  opts.artifacts_dir = report_dir;
  const sc::RunSummary summary = sc::run(cases, opts);
  if (summary.results.empty()) throw UsageError("conform: no case matched (suite '" + opts.suite + "', --only '" + opts.only_text + "')");
  std::cout << sc::results_table(summary);
  if (!json_file.empty()) softmarch::io::write_file_atomic(json_file, sc::results_json(summary, opts));
  if (!report_dir.empty()) {
    sc::write_report(report_dir, summary, opts);
    std::cout << "report: " << report_dir << "/index.html\n";
  }
  return summary.fail > 0 ? 1 : 0;
}

int run(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  if (args.empty()) {
    std::cerr << kMainHelp;
    return 2;
  }
  const std::string cmd = args[0];
  args.erase(args.begin());
  if (cmd == "--help" || cmd == "-h" || cmd == "help") {
    std::cout << kMainHelp;
    return 0;
  }
  if (cmd == "--version") {
    std::cout << "softmarch 0.1.0\n  " << softmarch::cgal::version() << "\n  " << softmarch::embree::version() << "\n  "
              << softmarch::bullet::version() << "\n  " << softmarch::vdb::version() << "\n  ";
    try {
      std::cout << "OSMesa: " << softmarch::osmesa::version() << "\n";
    } catch (const std::exception& e) {
      std::cout << "OSMesa: unavailable (" << e.what() << ")\n";
    }
    return 0;
  }
  if (cmd == "conform") return cmd_conform(args);
  if (cmd == "delaunay") return softmarch::app::cmd_delaunay(args);
  if (cmd == "tetra") return softmarch::app::cmd_tetra(args);
  if (cmd == "simulate") return softmarch::app::cmd_simulate(args);
  if (cmd == "render") return softmarch::app::cmd_render(args);
  if (cmd == "diff") return softmarch::app::cmd_diff(args);
  if (auto it = kPlanned.find(cmd); it != kPlanned.end()) {
    const bool help = !args.empty() && (args[0] == "--help" || args[0] == "-h");
    std::ostream& out = help ? std::cout : std::cerr;
    out << "usage: " << it->second.usage << "\n\n" << it->second.what << "\n\n"
        << "softmarch " << cmd << " is not built yet: it arrives with the " << it->second.issue << " capability.\n";
    return 2;
  }
  throw UsageError("unknown command '" + cmd + "' (see softmarch --help)");
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const UsageError& e) {
    std::cerr << "softmarch: " << e.what() << "\n";
    return 2;
  } catch (const softmarch::InputError& e) {
    std::cerr << "softmarch: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "softmarch: internal error: " << e.what() << "\n";
    return 3;
  }
}
