// softmarch/apps/commands.h — the subcommands that live in their own files.
#pragma once

#include <string>
#include <vector>

namespace softmarch::app {

int cmd_delaunay(const std::vector<std::string>& args);
int cmd_tetra(const std::vector<std::string>& args);

// Progress and summaries go to stdout; `--threads` and friends parse through these.
int parse_int(const std::string& option, const std::string& value, int lo, int hi);
double parse_double(const std::string& option, const std::string& value, double lo, double hi);

}  // namespace softmarch::app
