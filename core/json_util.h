// softmarch/core/json_util.h — strict JSON field access with messages naming file and pointer.
// Kept to .cpp files that parse JSON (it pulls in nlohmann/json).
#pragma once

#include <nlohmann/json.hpp>
#include <initializer_list>
#include <string>

#include "core/error.h"
#include "core/math.h"

namespace softmarch::json {

using nlohmann::json;

// Parses text; a syntax error becomes InputError(source, line, "...").
json parse(const std::string& text, const std::string& source);

std::string describe(const json& v);  // "a string", "the number 3", ... for messages

class Object {
 public:
  Object(const json& j, std::string source, std::string pointer);  // throws if j is not an object
  const std::string& pointer() const { return ptr_; }
  const std::string& source() const { return src_; }
  std::string child(const std::string& key) const { return ptr_ + "/" + key; }
  bool has(const std::string& key) const { return j_.contains(key); }
  const json& raw(const std::string& key) const { return j_.at(key); }
  const json& self() const { return j_; }
  [[noreturn]] void fail(const std::string& key, const std::string& message) const;
  [[noreturn]] void fail_here(const std::string& message) const;
  // Rejects keys not in `allowed`, naming the first unknown one and the keys it accepts.
  void only(std::initializer_list<const char*> allowed) const;

  double number(const std::string& key, double fallback) const;
  double number(const std::string& key) const;  // required
  double positive(const std::string& key, double fallback) const;
  double positive(const std::string& key) const;
  double non_negative(const std::string& key, double fallback) const;
  int integer(const std::string& key, int fallback, int lo, int hi) const;
  bool boolean(const std::string& key, bool fallback) const;
  std::string string(const std::string& key) const;
  std::string string(const std::string& key, const std::string& fallback) const;
  Vec3d vec3(const std::string& key, const Vec3d& fallback) const;
  Vec3d vec3(const std::string& key) const;
  Vec3d color(const std::string& key, const Vec3d& fallback) const;  // each component in [0, 1]

 private:
  const json& j_;
  std::string src_, ptr_;
};

}  // namespace softmarch::json
