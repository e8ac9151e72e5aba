// softmarch/core/scene_json.h — JSON-value entry points of the scene reader, for code that already
// holds parsed JSON (the conformance case loader). Include only from .cpp files.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "core/sdf_node.h"

namespace softmarch {
SdfNode sdf_from_json(const nlohmann::json& j, const std::string& source, const std::string& pointer);
}
