#include "ros2msg.hpp"

#include <cctype>
#include <map>
#include <set>
#include <vector>

namespace tbt::recorder {

namespace {

struct Field {
  std::string type;  // IDL type as written (scoped or not)
  bool sequence = false;
  std::string array;  // "[9]" for a fixed array, else ""
  std::string name;
};
struct Struct {
  std::string scope;  // "sensor_msgs::msg::dds_"
  std::vector<Field> fields;
};

// Identifiers, numbers and single-character punctuation, "::" as one token; comments dropped.
std::vector<std::string> tokenize(const std::string& text) {
  std::vector<std::string> out;
  for (std::size_t i = 0; i < text.size();) {
    const char c = text[i];
    if (std::isspace(static_cast<unsigned char>(c))) {
      ++i;
    } else if (text.compare(i, 2, "//") == 0) {
      i = text.find('\n', i);
      if (i == std::string::npos) break;
    } else if (text.compare(i, 2, "/*") == 0) {
      i = text.find("*/", i + 2);
      if (i == std::string::npos) break;
      i += 2;
    } else if (text.compare(i, 2, "::") == 0) {
      out.emplace_back("::");
      i += 2;
    } else if (std::isalnum(static_cast<unsigned char>(c)) || c == '_') {
      std::size_t j = i;
      while (j < text.size() &&
             (std::isalnum(static_cast<unsigned char>(text[j])) || text[j] == '_'))
        ++j;
      out.push_back(text.substr(i, j - i));
      i = j;
    } else if (c == '"') {
      const std::size_t j = text.find('"', i + 1);
      if (j == std::string::npos) break;
      out.push_back(text.substr(i, j + 1 - i));
      i = j + 1;
    } else {
      out.emplace_back(1, c);
      ++i;
    }
  }
  return out;
}

std::string join(const std::vector<std::string>& scope) {
  std::string s;
  for (const auto& p : scope) s += (s.empty() ? "" : "::") + p;
  return s;
}

Result<std::map<std::string, Struct>> parse(const std::string& idl) {
  const auto t = tokenize(idl);
  std::map<std::string, Struct> structs;
  std::vector<std::string> scope;
  std::size_t i = 0;
  auto fail = [&](const std::string& what) {
    return make_error("ros2msg: the IDL at token " + std::to_string(i) + " ('" +
                      (i < t.size() ? t[i] : std::string("end")) + "'): " + what);
  };
  // A possibly scoped name at t[i]: "a::b::C" -> returns it, i past it.
  auto scoped = [&]() {
    std::string n = t[i++];
    while (i + 1 < t.size() && t[i] == "::") {
      n += "::" + t[i + 1];
      i += 2;
    }
    return n;
  };
  while (i < t.size()) {
    if (t[i] == "module" && i + 2 < t.size() && t[i + 2] == "{") {
      scope.push_back(t[i + 1]);
      i += 3;
    } else if (t[i] == "}") {
      if (scope.empty()) return fail("a '}' closes nothing");
      scope.pop_back();
      ++i;
      if (i < t.size() && t[i] == ";") ++i;
    } else if (t[i] == "const") {
      while (i < t.size() && t[i] != ";") ++i;
      ++i;
    } else if (t[i] == "struct" && i + 2 < t.size() && t[i + 2] == "{") {
      Struct s;
      s.scope = join(scope);
      const std::string name = (s.scope.empty() ? "" : s.scope + "::") + t[i + 1];
      i += 3;
      while (i < t.size() && t[i] != "}") {
        Field f;
        if (t[i] == "sequence") {
          if (i + 1 >= t.size() || t[i + 1] != "<") return fail("sequence without '<'");
          i += 2;
          f.type = scoped();
          f.sequence = true;
          if (i >= t.size() || t[i] != ">") return fail("a bounded or nested sequence");
          ++i;
        } else {
          f.type = scoped();
        }
        if (i >= t.size()) return fail("a field without a name");
        f.name = t[i++];
        if (i + 2 < t.size() && t[i] == "[" && t[i + 2] == "]") {
          f.array = "[" + t[i + 1] + "]";
          i += 3;
        }
        if (i >= t.size() || t[i] != ";") return fail("expected ';' after field " + f.name);
        ++i;
        s.fields.push_back(std::move(f));
      }
      if (i >= t.size()) return fail("struct " + name + " is not closed");
      ++i;  // '}'
      if (i < t.size() && t[i] == ";") ++i;
      structs[name] = std::move(s);
    } else {
      return fail("not a module, struct or constant");
    }
  }
  return structs;
}

const std::map<std::string, std::string>& primitives() {
  static const std::map<std::string, std::string> m = {
      {"boolean", "bool"},   {"octet", "byte"},    {"char", "char"},     {"int8", "int8"},
      {"uint8", "uint8"},    {"int16", "int16"},   {"uint16", "uint16"}, {"int32", "int32"},
      {"uint32", "uint32"},  {"int64", "int64"},   {"uint64", "uint64"}, {"float", "float32"},
      {"double", "float64"}, {"string", "string"},
  };
  return m;
}

// `type` as written inside `scope`, resolved to a struct's full name (innermost scope first).
std::string resolve(const std::map<std::string, Struct>& structs, const std::string& scope,
                    const std::string& type) {
  std::string s = scope;
  while (true) {
    const std::string candidate = s.empty() ? type : s + "::" + type;
    if (structs.contains(candidate)) return candidate;
    if (s.empty()) return {};
    const auto at = s.rfind("::");
    s = at == std::string::npos ? std::string() : s.substr(0, at);
  }
}

// "std_msgs::msg::dds_::Header_" -> "std_msgs/Header" (how a .msg file names another type).
std::string msg_reference(const std::string& idl_name) {
  const std::string full = ros2_type_name(idl_name);
  const auto first = full.find('/');
  const auto last = full.rfind('/');
  return first == std::string::npos ? full : full.substr(0, first) + full.substr(last);
}

}  // namespace

std::string ros2_type_name(const std::string& idl_name) {
  const std::string marker = "::msg::dds_::";
  const auto at = idl_name.find(marker);
  if (at == std::string::npos || at == 0 || idl_name.back() != '_') return {};
  const std::string package = idl_name.substr(0, at);
  const std::string name =
      idl_name.substr(at + marker.size(), idl_name.size() - at - marker.size() - 1);
  if (name.empty() || package.find("::") != std::string::npos ||
      name.find("::") != std::string::npos)
    return {};
  return package + "/msg/" + name;
}

std::string ros2_topic_name(const std::string& dds_topic) {
  return dds_topic.rfind("rt/", 0) == 0 ? dds_topic.substr(2) : dds_topic;
}

std::string dds_topic_name(const std::string& ros2_topic) {
  return ros2_topic.rfind('/', 0) == 0 ? "rt" + ros2_topic : ros2_topic;
}

Result<std::string> ros2msg_schema(const std::string& idl_text, const std::string& idl_name) {
  auto parsed = parse(idl_text);
  if (!parsed) return std::unexpected(parsed.error());
  const auto& structs = *parsed;
  if (!structs.contains(idl_name))
    return make_error("ros2msg: no struct " + idl_name + " in the IDL");
  std::string out;
  std::vector<std::string> pending{idl_name};
  std::set<std::string> done;
  while (!pending.empty()) {
    const std::string name = pending.front();
    pending.erase(pending.begin());
    if (!done.insert(name).second) continue;
    if (name != idl_name) {
      out += std::string(80, '=') + "\nMSG: " + msg_reference(name) + "\n";
    }
    const Struct& s = structs.at(name);
    for (const auto& f : s.fields) {
      std::string type;
      if (auto p = primitives().find(f.type); p != primitives().end()) {
        type = p->second;
      } else {
        const std::string full = resolve(structs, s.scope, f.type);
        if (full.empty() || ros2_type_name(full).empty())
          return make_error("ros2msg: " + name + "." + f.name + ": unknown type " + f.type);
        type = msg_reference(full);
        pending.push_back(full);
      }
      out += type + (f.sequence ? "[]" : "") + f.array + " " + f.name + "\n";
    }
  }
  return out;
}

}  // namespace tbt::recorder
