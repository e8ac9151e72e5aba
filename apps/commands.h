// softmarch/apps/commands.h — the subcommands that live in their own files.
#pragma once

#include <string>
#include <vector>

#include "core/backend.h"

namespace softmarch::app {

int cmd_delaunay(const std::vector<std::string>& args);
int cmd_tetra(const std::vector<std::string>& args);
int cmd_simulate(const std::vector<std::string>& args);
int cmd_render(const std::vector<std::string>& args);
int cmd_diff(const std::vector<std::string>& args);

// The option loop the commands share: while (a.next()) { if (a.is("-o")) out = a.value(); ... }.
class ArgList {
 public:
  ArgList(const std::vector<std::string>& args, std::string command) : args_(args), command_(std::move(command)) {}
  bool next() { return ++i_ < static_cast<long>(args_.size()); }
  const std::string& arg() const { return args_[static_cast<std::size_t>(i_)]; }
  bool is(const char* option) const { return arg() == option; }
  bool positional() const { return arg().empty() || arg()[0] != '-'; }
  std::string value();        // the option's value: the next argument (UsageError when missing)
  int int_value(int lo, int hi);           // the value as an integer in [lo, hi]
  double double_value(double lo, double hi);  // the value as a finite number in [lo, hi]
  [[noreturn]] void unknown() const;  // UsageError: unknown option

 private:
  const std::vector<std::string>& args_;
  std::string command_;
  long i_ = -1;
};

// The delaunay backend called `impl`, or UsageError listing the ones this build has.
const DelaunayBackend& delaunay_backend(const std::string& impl);
// The simulate backend called `impl` (UsageError when unknown or unavailable here).
const SimulateBackend& simulate_backend(const std::string& impl);
// The render backend called `impl` (UsageError when unknown or unavailable here).
const RenderBackend& render_backend(const std::string& impl);

// Progress and summaries go to stdout; `--threads` and friends parse through these.
int parse_int(const std::string& option, const std::string& value, int lo, int hi);
double parse_double(const std::string& option, const std::string& value, double lo, double hi);

}  // namespace softmarch::app
