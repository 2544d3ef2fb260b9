#pragma once
// A small command-line parser shared by the processes: `--name value` and `--flag`, with a clear
// message naming the option that is wrong. No dependency beyond the standard library.
#include <algorithm>
#include <charconv>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "tbt/core/error.hpp"

namespace tbt::cli {

class Args {
 public:
  // `options`: names taking a value; `flags`: names without one (both without the leading --).
  static Result<Args> parse(int argc, char** argv, const std::set<std::string>& options,
                            const std::set<std::string>& flags) {
    Args a;
    for (int i = 1; i < argc; ++i) {
      std::string arg = argv[i];
      if (arg.rfind("--", 0) != 0) return make_error("unexpected argument '" + arg + "'");
      std::string name = arg.substr(2);
      std::string value;
      bool has_value = false;
      if (auto eq = name.find('='); eq != std::string::npos) {
        value = name.substr(eq + 1);
        name = name.substr(0, eq);
        has_value = true;
      }
      if (flags.count(name)) {
        if (has_value) return make_error("option --" + name + " takes no value");
        a.flags_.insert(name);
      } else if (options.count(name)) {
        if (!has_value) {
          if (i + 1 >= argc) return make_error("option --" + name + " needs a value");
          value = argv[++i];
        }
        a.values_[name] = value;
      } else {
        return make_error("unknown option --" + name);
      }
    }
    return a;
  }

  bool flag(const std::string& name) const { return flags_.count(name) > 0; }
  bool has(const std::string& name) const { return values_.count(name) > 0; }
  std::string get(const std::string& name, std::string fallback = {}) const {
    auto it = values_.find(name);
    return it == values_.end() ? fallback : it->second;
  }
  // A comma-separated option ("--topics a,b"): its items, empty ones skipped; none when absent.
  std::vector<std::string> list(const std::string& name) const {
    std::vector<std::string> out;
    const std::string s = get(name);
    for (std::size_t at = 0; at <= s.size();) {
      const std::size_t end = std::min(s.find(',', at), s.size());
      if (end > at) out.push_back(s.substr(at, end - at));
      at = end + 1;
    }
    return out;
  }
  Result<double> number(const std::string& name, double fallback, double lo, double hi) const {
    auto it = values_.find(name);
    if (it == values_.end()) return fallback;
    double v = 0;
    const auto& s = it->second;
    auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
    if (ec != std::errc() || p != s.data() + s.size()) {
      return make_error("option --" + name + ": '" + s + "' is not a number");
    }
    if (v < lo || v > hi) {
      return make_error("option --" + name + ": " + s + " is outside [" + std::to_string(lo) +
                        ", " + std::to_string(hi) + "]");
    }
    return v;
  }

 private:
  std::map<std::string, std::string> values_;
  std::set<std::string> flags_;
};

}  // namespace tbt::cli
