#include "core/json_util.h"

#include <cmath>
#include <sstream>

namespace softmarch::json {

json parse(const std::string& text, const std::string& source) {
  try {
    return json::parse(text);
  } catch (const json::parse_error& e) {
    std::size_t line = 1, col = 1;
    const std::size_t upto = std::min<std::size_t>(e.byte == 0 ? 0 : e.byte - 1, text.size());
    for (std::size_t i = 0; i < upto; ++i) {
      if (text[i] == '\n') { ++line; col = 1; } else { ++col; }
    }
    std::string what = e.what();
    if (const auto p = what.find("syntax error"); p != std::string::npos) what = what.substr(p);
    if (text.find_first_not_of(" \t\r\n") == std::string::npos) what = "empty file, expected a JSON object";
    throw InputError(source, line, "column " + std::to_string(col) + ": invalid JSON: " + what);
  } catch (const json::exception& e) {  // e.g. a number too large for a double (1e999)
    std::string what = e.what();
    if (const auto p = what.find("] "); p != std::string::npos) what = what.substr(p + 2);
    // The exception carries no position: find the quoted token ("number overflow parsing
    // '1e999'") in the text to name its line and column (its first occurrence as a token).
    std::size_t line = 0, col = 0;
    const auto q0 = what.find('\''), q1 = q0 == std::string::npos ? q0 : what.find('\'', q0 + 1);
    if (q1 != std::string::npos && q1 > q0 + 1) {
      const std::string token = what.substr(q0 + 1, q1 - q0 - 1);
      for (std::size_t at = text.find(token); at != std::string::npos; at = text.find(token, at + 1)) {
        const bool starts = at == 0 || std::string(" \t\r\n[,:").find(text[at - 1]) != std::string::npos;
        const std::size_t end = at + token.size();
        const bool ends = end == text.size() || std::string(" \t\r\n],}").find(text[end]) != std::string::npos;
        if (!starts || !ends) continue;
        line = 1;
        col = 1;
        for (std::size_t i = 0; i < at; ++i) {
          if (text[i] == '\n') { ++line; col = 1; } else { ++col; }
        }
        break;
      }
    }
    if (line > 0) throw InputError(source, line, "column " + std::to_string(col) + ": invalid JSON: " + what);
    throw InputError(source, 0, "invalid JSON: " + what);
  }
}

std::string describe(const json& v) {
  switch (v.type()) {
    case json::value_t::null: return "null";
    case json::value_t::boolean: return v.get<bool>() ? "true" : "false";
    case json::value_t::string: return "the string \"" + v.get<std::string>().substr(0, 40) + "\"";
    case json::value_t::array: return "an array of " + std::to_string(v.size());
    case json::value_t::object: return "an object";
    default: {
      std::ostringstream s;
      s << "the number " << v.dump();
      return s.str();
    }
  }
}

Object::Object(const json& j, std::string source, std::string pointer) : j_(j), src_(std::move(source)), ptr_(std::move(pointer)) {
  if (!j_.is_object()) throw InputError(src_, 0, ptr_.empty() ? "/" : ptr_, "expected an object, got " + describe(j_));
}

void Object::fail(const std::string& key, const std::string& message) const { throw InputError(src_, 0, child(key), message); }
void Object::fail_here(const std::string& message) const { throw InputError(src_, 0, ptr_.empty() ? "/" : ptr_, message); }

void Object::only(std::initializer_list<const char*> allowed) const {
  for (auto it = j_.begin(); it != j_.end(); ++it) {
    bool ok = false;
    for (const char* a : allowed) ok = ok || it.key() == a;
    if (!ok) {
      std::string list;
      for (const char* a : allowed) list += std::string(list.empty() ? "" : ", ") + a;
      fail(it.key(), "unknown key \"" + it.key() + "\" (expected one of: " + list + ")");
    }
  }
}

double Object::number(const std::string& key) const {
  if (!has(key)) fail(key, "required number is missing");
  const json& v = j_.at(key);
  if (!v.is_number()) fail(key, "expected a number, got " + describe(v));
  const double d = v.get<double>();
  if (!std::isfinite(d)) fail(key, "expected a finite number");
  return d;
}
double Object::number(const std::string& key, double fallback) const { return has(key) ? number(key) : fallback; }
double Object::positive(const std::string& key) const {
  const double d = number(key);
  if (!(d > 0)) fail(key, "expected a positive number, got " + j_.at(key).dump());
  return d;
}
double Object::positive(const std::string& key, double fallback) const { return has(key) ? positive(key) : fallback; }
double Object::non_negative(const std::string& key, double fallback) const {
  if (!has(key)) return fallback;
  const double d = number(key);
  if (!(d >= 0)) fail(key, "expected a number ≥ 0, got " + j_.at(key).dump());
  return d;
}
int Object::integer(const std::string& key, int fallback, int lo, int hi) const {
  if (!has(key)) return fallback;
  const json& v = j_.at(key);
  if (!v.is_number_integer()) fail(key, "expected an integer, got " + describe(v));
  const long long i = v.get<long long>();
  if (i < lo || i > hi) fail(key, "expected an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " + std::to_string(i));
  return static_cast<int>(i);
}
bool Object::boolean(const std::string& key, bool fallback) const {
  if (!has(key)) return fallback;
  const json& v = j_.at(key);
  if (!v.is_boolean()) fail(key, "expected true or false, got " + describe(v));
  return v.get<bool>();
}
std::string Object::string(const std::string& key) const {
  if (!has(key)) fail(key, "required string is missing");
  const json& v = j_.at(key);
  if (!v.is_string()) fail(key, "expected a string, got " + describe(v));
  return v.get<std::string>();
}
std::string Object::string(const std::string& key, const std::string& fallback) const { return has(key) ? string(key) : fallback; }
Vec3d Object::vec3(const std::string& key) const {
  if (!has(key)) fail(key, "required [x, y, z] is missing");
  const json& v = j_.at(key);
  if (!v.is_array() || v.size() != 3) fail(key, "expected an array of 3 numbers, got " + describe(v));
  Vec3d out;
  for (int i = 0; i < 3; ++i) {
    if (!v[i].is_number()) throw InputError(src_, 0, child(key) + "/" + std::to_string(i), "expected a number, got " + describe(v[i]));
    out[i] = v[i].get<double>();
    if (!std::isfinite(out[i])) throw InputError(src_, 0, child(key) + "/" + std::to_string(i), "expected a finite number");
  }
  return out;
}
Vec3d Object::vec3(const std::string& key, const Vec3d& fallback) const { return has(key) ? vec3(key) : fallback; }
Vec3d Object::color(const std::string& key, const Vec3d& fallback) const {
  const Vec3d c = vec3(key, fallback);
  for (int i = 0; i < 3; ++i)
    if (c[i] < 0 || c[i] > 1) throw InputError(src_, 0, child(key) + "/" + std::to_string(i), "a colour component must be in [0, 1]");
  return c;
}

}  // namespace softmarch::json
