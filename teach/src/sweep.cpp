#include "tbt/teach/sweep.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <map>
#include <mutex>
#include <sstream>
#include <thread>

#include "tbt/analysis/svg.hpp"
#include "tbt/teach/fast.hpp"

namespace tbt::teach {
namespace {

constexpr double kPapersRatio = 96.0 / 868.0;  // ≈ 11 %

struct Stat {
  double mean = 0.0;
  double sd = 0.0;
};

Stat stat(const std::vector<double>& v) {
  Stat s;
  if (v.empty()) return s;
  for (double x : v) s.mean += x;
  s.mean /= static_cast<double>(v.size());
  if (v.size() > 1) {
    double ss = 0.0;
    for (double x : v) ss += (x - s.mean) * (x - s.mean);
    s.sd = std::sqrt(ss / static_cast<double>(v.size() - 1));  // sample sd over seeds
  }
  return s;
}

std::string fixed(double v, int digits) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.*f", digits, v);
  return buffer;
}

std::string pm(const Stat& s, int digits, double scale = 1.0) {
  return fixed(s.mean * scale, digits) + " ± " + fixed(s.sd * scale, digits);
}

}  // namespace

Result<Config> make_config(const std::string& kernel, const Refinements& r) {
  if (kernel == "protocol") {
    // Anything but the context floor (which it has no use for) is a refinement it lacks.
    if (r != Refinements{.context_floor = r.context_floor}) {
      return make_error("the protocol reader takes no refinements");
    }
    Config c;
    c.name = kernel;
    c.protocol = true;
    return c;
  }
  auto k = interp::parse_kernel(kernel);
  if (!k) return std::unexpected(k.error());
  Config c;
  c.options.kernel = *k;
  c.options.residual = r.residual;
  c.options.projection_gamma = r.gamma;
  c.options.symmetry = r.symmetry;
  c.options.balance = r.balance;
  c.options.context_floor = r.context_floor;
  if (r.decompose && *k != interp::Kernel::kTbtNormalised && *k != interp::Kernel::kTbtAverage) {
    return make_error("decompose needs a kernel that superposes whole (tbt-norm, tbt-avg)");
  }
  c.options.decompose = r.decompose;
  if (r.pattern_scales && *k != interp::Kernel::kTbtAverage) {
    return make_error("pattern scales need the averaging kernel (tbt-avg)");
  }
  c.options.pattern_scales = r.pattern_scales;
  if (r.derive_parts && *k != interp::Kernel::kTbtNormalised && *k != interp::Kernel::kTbtAverage) {
    return make_error("derived parts need a kernel that superposes whole (tbt-norm, tbt-avg)");
  }
  c.options.derive_parts = r.derive_parts;
  if ((r.refresh_parts || r.split_parts || r.share_parts) && !r.derive_parts) {
    return make_error("refreshed and split parts need derived parts");
  }
  c.options.refresh_parts = r.refresh_parts;
  c.options.split_parts = r.split_parts;
  c.options.share_parts = r.share_parts;
  c.options.near_patches = r.near_patches;
  if (r.complete && !r.near_patches) return make_error("completed patterns need near patches");
  c.options.complete_patterns = r.complete;
  c.options.push_prior = r.push;
  if (r.accept && !r.derive_parts) return make_error("accepted inferences need derived parts");
  c.options.accept_inferred = r.accept;
  if (r.undamped && *k != interp::Kernel::kTbtAverage) {
    return make_error("undamped superposition needs the averaging kernel (tbt-avg)");
  }
  c.options.damp_unexplained = !r.undamped;
  if (r.majority && *k != interp::Kernel::kTbtAverage) {
    return make_error("the majority meaning needs the averaging kernel (tbt-avg)");
  }
  c.options.majority_meaning = r.majority;
  c.options.cog_velocity = r.cog_velocity;
  c.name = kernel;
  if (r.residual) c.name += "+residual";
  if (r.gamma >= 0.0) c.name += "+gamma";
  if (r.symmetry) c.name += "+symmetry";
  if (r.balance) c.name += "+balance";
  if (r.decompose) c.name += "+decompose";
  if (r.pattern_scales) c.name += "+pscale";
  if (r.derive_parts) c.name += "+derive";
  if (r.refresh_parts) c.name += "+refresh";
  if (r.split_parts) c.name += "+split";
  if (r.share_parts) c.name += "+share";
  if (r.near_patches) c.name += "+near";
  if (r.undamped) c.name += "+undamped";
  if (r.majority) c.name += "+majority";
  if (r.complete) c.name += "+complete";
  if (r.push) c.name += "+push";
  if (r.accept) c.name += "+accept";
  if (r.context_floor <= 0.0) {
    c.name += "+nofloor";
  } else if (r.context_floor != interp::kDefaultContextFloor) {
    c.name += "+floor=" + fixed(r.context_floor, 3);
  }
  if (r.cog_velocity) c.name += "+cog";
  return c;
}

Config recommended_config() {
  const interp::Options o = interp::recommended_options();
  Config c =
      *make_config(interp::kernel_name(o.kernel),
                   {.residual = o.residual,
                    .gamma = o.projection_gamma,
                    .symmetry = o.symmetry,
                    .balance = o.balance,
                    .context_floor = o.context_floor,
                    .decompose = o.decompose,
                    .pattern_scales = o.pattern_scales,
                    .derive_parts = o.derive_parts,
                    .cog_velocity = o.cog_velocity,
                    .refresh_parts = o.refresh_parts,
                    .split_parts = o.split_parts,
                    .share_parts = o.share_parts,
                    .near_patches = o.near_patches,
                    .undamped = o.kernel == interp::Kernel::kTbtAverage && !o.damp_unexplained,
                    .majority = o.kernel == interp::Kernel::kTbtAverage && o.majority_meaning,
                    .complete = o.near_patches && o.complete_patterns,
                    .push = o.push_prior,
                    .accept = o.accept_inferred});
  c.options = o;  // every field, not only those the name spells
  return c;
}

std::vector<Config> standard_configs(double gamma, double context_floor) {
  struct Set {
    bool residual, gamma, symmetry, balance;
  };
  const Set sets[] = {
      {false, false, false, false}, {true, false, false, false}, {false, true, false, false},
      {false, false, true, false},  {false, false, false, true}, {true, true, false, false},
      {true, false, true, false},   {true, false, false, true},  {true, true, true, true}};
  std::vector<Config> out;
  for (const char* kernel : {"tbt", "tbt-norm", "tbt-avg", "naive", "knn"}) {
    for (const Set& s : sets) {
      out.push_back(*make_config(kernel, {.residual = s.residual,
                                          .gamma = s.gamma ? gamma : -1.0,
                                          .symmetry = s.symmetry,
                                          .balance = s.balance,
                                          .context_floor = context_floor}));
    }
  }
  if (context_floor > 0.0) {
    out.push_back(*make_config("tbt", {.context_floor = 0.0}));
    out.push_back(*make_config("tbt-norm", {.residual = true, .context_floor = 0.0}));
    out.push_back(*make_config("tbt-avg", {.context_floor = 0.0}));
  }
  out.push_back(*make_config("tbt-norm", {.context_floor = context_floor, .decompose = true}));
  out.push_back(*make_config("tbt-avg", {.context_floor = context_floor, .decompose = true}));
  out.push_back(*make_config("tbt-avg", {.context_floor = context_floor, .pattern_scales = true}));
  out.push_back(*make_config(
      "tbt-avg", {.context_floor = context_floor, .decompose = true, .pattern_scales = true}));
  out.push_back(*make_config("tbt-avg", {.context_floor = context_floor, .derive_parts = true}));
  out.push_back(*make_config(
      "tbt-avg", {.context_floor = context_floor, .decompose = true, .derive_parts = true}));
  out.push_back(*make_config(
      "tbt-avg", {.context_floor = context_floor, .derive_parts = true, .cog_velocity = true}));
  out.push_back(*make_config(
      "tbt-avg", {.context_floor = context_floor, .derive_parts = true, .refresh_parts = true}));
  out.push_back(*make_config(
      "tbt-avg", {.context_floor = context_floor, .derive_parts = true, .split_parts = true}));
  out.push_back(*make_config(
      "tbt-avg", {.context_floor = context_floor, .derive_parts = true, .share_parts = true}));
  // Split and shared parts, then each later default in turn on top of the one before.
  Refinements parts{.context_floor = context_floor,
                    .derive_parts = true,
                    .split_parts = true,
                    .share_parts = true};
  out.push_back(*make_config("tbt-avg", parts));
  out.push_back(*make_config("tbt-avg", {.context_floor = context_floor, .near_patches = true}));
  for (bool Refinements::*next :
       {&Refinements::near_patches, &Refinements::undamped, &Refinements::majority,
        &Refinements::complete, &Refinements::accept}) {
    parts.*next = true;
    out.push_back(*make_config("tbt-avg", parts));
  }
  // The push prior (not a default: interp::Options::push_prior) on top of the default it was
  // measured against, before accepted inferences.
  parts.accept = false;
  parts.push = true;
  out.push_back(*make_config("tbt-avg", parts));
  out.push_back(*make_config("protocol"));
  return out;
}

Result<std::vector<RunRow>> run_sweep(const std::vector<Profile>& profiles,
                                      const robot::Description& robot,
                                      const std::vector<Config>& configs, int seeds, int jobs,
                                      Measurement measurement) {
  struct Job {
    std::size_t config, profile;
    std::uint64_t seed;
  };
  std::vector<Job> work;
  for (std::size_t c = 0; c < configs.size(); ++c) {
    for (std::size_t p = 0; p < profiles.size(); ++p) {
      for (int s = 0; s < seeds; ++s) {
        work.push_back({c, p, profiles[p].seed + static_cast<std::uint64_t>(s)});
      }
    }
  }
  std::vector<RunRow> rows(work.size());
  std::atomic<std::size_t> next{0};
  std::mutex error_mutex;
  std::optional<Error> first_error;
  const auto worker = [&] {
    for (std::size_t i = next++; i < work.size(); i = next++) {
      const Job& job = work[i];
      auto m = run_fast(profiles[job.profile], robot, configs[job.config].options, job.seed, {},
                        measurement, configs[job.config].protocol);
      if (!m) {
        std::lock_guard lock(error_mutex);
        if (!first_error) first_error = m.error();
        return;
      }
      m->log.shrink_to_fit();
      rows[i] = {configs[job.config].name, profiles[job.profile].name,
                 profiles[job.profile].tolerance, job.seed, std::move(*m)};
    }
  };
  std::vector<std::thread> threads;
  for (int t = 1; t < std::max(jobs, 1); ++t) threads.emplace_back(worker);
  worker();
  for (std::thread& t : threads) t.join();
  if (first_error) return std::unexpected(*first_error);
  return rows;
}

Goals goals_of(const RunRow& row) {
  const RunMetrics& m = row.metrics;
  Goals g;
  g.falling = m.touches >= 4 && m.ratio_last_quarter < 0.5 * m.ratio_first_quarter;
  g.below_papers = m.ratio < kPapersRatio;
  g.within_tolerance = m.final_error <= row.tolerance + 1e-9;
  return g;
}

std::string runs_csv(const std::vector<RunRow>& rows) {
  std::ostringstream s;
  s << "config,teacher,seed,touches,taught,accepted,missed,misplaced,slider_joints,edits,ratio,"
       "ratio_q1,ratio_q4,final_error,final_rms,keyframes,keyframes_within,modelled_min,"
       "editor_min,wall_s,taught_new,taught_misplaced,taught_wrong,taught_small,taught_large,"
       "noticed,corrections_per_touch,first_uses\n";
  for (const RunRow& r : rows) {
    const RunMetrics& m = r.metrics;
    s << r.config << ',' << r.teacher << ',' << r.seed << ',' << m.touches << ',' << m.taught << ','
      << m.accepted << ',' << m.missed << ',' << m.misplaced << ',' << m.slider_joints << ','
      << m.edits << ',' << fixed(m.ratio, 4) << ',' << fixed(m.ratio_first_quarter, 4) << ','
      << fixed(m.ratio_last_quarter, 4) << ',' << fixed(m.final_error, 4) << ','
      << fixed(m.final_rms, 4) << ',' << m.keyframes << ',' << m.keyframes_within << ','
      << fixed(m.modelled_minutes, 2) << ',' << fixed(m.editor_minutes, 2) << ','
      << fixed(m.wall_s, 4) << ',' << m.taught_new << ',' << m.taught_misplaced << ','
      << m.taught_wrong << ',' << m.taught_small << ',' << m.taught_large << ',' << m.noticed << ','
      << fixed(m.corrections_per_touch, 4) << ',' << m.first_uses << '\n';
  }
  return s.str();
}

BestConfig best_config(const std::vector<RunRow>& rows, const std::vector<Config>& configs) {
  BestConfig best;
  double best_taught = 1e300;
  for (const Config& c : configs) {
    if (c.protocol) continue;
    // Sum over teachers of the mean over seeds.
    std::map<std::string, std::pair<double, int>> per_teacher;
    int runs = 0, within = 0;
    for (const RunRow& r : rows) {
      if (r.config != c.name) continue;
      auto& [sum, n] = per_teacher[r.teacher];
      sum += static_cast<double>(r.metrics.taught);
      ++n;
      ++runs;
      within += r.metrics.final_error <= 1.5 * r.tolerance ? 1 : 0;
    }
    if (runs == 0) continue;
    double taught = 0.0;
    for (const auto& [teacher, sn] : per_teacher) taught += sn.first / sn.second;
    const bool ok = within >= 0.9 * runs;
    const double share = static_cast<double>(within) / runs;
    const double best_share = best.runs ? static_cast<double>(best.within) / best.runs : -1.0;
    bool better = best.name.empty() || (ok && !best.qualified);
    if (!better && ok == best.qualified) {
      // Among the qualified the fewest teachings; among the rest the most runs within first.
      better = ok ? taught < best_taught
                  : share > best_share || (share == best_share && taught < best_taught);
    }
    if (better) {
      best = {c.name, ok, runs, within};
      best_taught = taught;
    }
  }
  return best;
}

std::string best_config_sentence(const BestConfig& best) {
  std::ostringstream s;
  if (best.name.empty()) return "No configuration ran.";
  if (best.qualified) {
    s << "Fewest teachings among the configurations with at least 90 % of the runs within 1.5 x "
         "tolerance: **"
      << best.name << "**.";
  } else {
    s << "**No configuration had at least 90 % of its runs within 1.5 x tolerance.** The one "
         "with the most runs within (then the fewest teachings), marked below, is **"
      << best.name << "** (" << best.within << " of " << best.runs << " runs).";
  }
  return s.str();
}

Result<std::vector<RunRow>> parse_runs_csv(std::string_view text,
                                           const std::vector<Profile>& profiles) {
  std::vector<RunRow> rows;
  std::size_t line_no = 0;
  std::size_t begin = 0;
  while (begin < text.size()) {
    std::size_t end = text.find('\n', begin);
    if (end == std::string_view::npos) end = text.size();
    const std::string line(text.substr(begin, end - begin));
    begin = end + 1;
    ++line_no;
    if (line_no == 1 || line.empty()) continue;  // the header
    std::vector<std::string> f;
    std::stringstream in(line);
    for (std::string field; std::getline(in, field, ',');) f.push_back(field);
    if (f.size() < 25) {
      return make_error("runs.csv:" + std::to_string(line_no) + ": " + std::to_string(f.size()) +
                        " fields, expected 25");
    }
    RunRow r;
    r.config = f[0];
    r.teacher = f[1];
    auto p = std::ranges::find(profiles, r.teacher, &Profile::name);
    if (p == profiles.end()) {
      return make_error("runs.csv:" + std::to_string(line_no) + ": teacher '" + r.teacher +
                        "' is not among the profiles");
    }
    r.tolerance = p->tolerance;
    try {
      r.seed = std::stoull(f[2]);
      RunMetrics& m = r.metrics;
      std::size_t* counts[] = {&m.touches,   &m.taught,        &m.accepted, &m.missed,
                               &m.misplaced, &m.slider_joints, &m.edits};
      for (std::size_t i = 0; i < 7; ++i) *counts[i] = std::stoull(f[3 + i]);
      m.ratio = std::stod(f[10]);
      m.ratio_first_quarter = std::stod(f[11]);
      m.ratio_last_quarter = std::stod(f[12]);
      m.final_error = std::stod(f[13]);
      m.final_rms = std::stod(f[14]);
      m.keyframes = std::stoull(f[15]);
      m.keyframes_within = std::stoull(f[16]);
      m.modelled_minutes = std::stod(f[17]);
      m.editor_minutes = std::stod(f[18]);
      m.wall_s = std::stod(f[19]);
      std::size_t* why[] = {&m.taught_new, &m.taught_misplaced, &m.taught_wrong, &m.taught_small,
                            &m.taught_large};
      for (std::size_t i = 0; i < 5; ++i) *why[i] = std::stoull(f[20 + i]);
      // Written since the corrections were counted (earlier files: taught only).
      if (f.size() >= 27) {
        m.noticed = std::stoull(f[25]);
        m.corrections_per_touch = std::stod(f[26]);
      } else {
        m.corrections_per_touch = m.ratio;
      }
      if (f.size() >= 28) m.first_uses = std::stoull(f[27]);
    } catch (const std::exception&) {
      return make_error("runs.csv:" + std::to_string(line_no) + ": a field is not a number");
    }
    rows.push_back(std::move(r));
  }
  return rows;
}

std::string teacher_kind(std::string_view name) {
  const std::size_t dash = name.rfind('-');
  if (dash == std::string_view::npos || dash == 0 || dash + 1 == name.size()) return {};
  for (std::size_t i = dash + 1; i < name.size(); ++i) {
    if (name[i] < '0' || name[i] > '9') return {};
  }
  return std::string(name.substr(0, dash));
}

std::string summary_markdown(const std::vector<RunRow>& rows, const std::vector<Config>& configs,
                             const std::vector<Profile>& profiles, const std::string& best) {
  std::ostringstream s;
  const auto cell_rows = [&](const std::string& config, const std::string& teacher) {
    std::vector<const RunRow*> out;
    for (const RunRow& r : rows) {
      if (r.config == config && r.teacher == teacher) out.push_back(&r);
    }
    return out;
  };
  const auto collect = [](const std::vector<const RunRow*>& cell, auto field) {
    std::vector<double> v;
    for (const RunRow* r : cell) v.push_back(field(*r));
    return stat(v);
  };
  std::size_t seeds = 0;
  for (const Profile& p : profiles) {
    for (const Config& c : configs) seeds = std::max(seeds, cell_rows(c.name, p.name).size());
  }
  s << "Mean ± sd over " << seeds << " seeds per cell. *taught* = instructions taught (pedal), "
    << "*ratio* = taught / touches over the session, *corr* = every correction (teachings, "
    << "joints set by sliders, touches undone and redone) / touches, *Q1*/*Q4* = the ratio over "
       "the first/last "
    << "quarter of the touches, *err* = largest final |target − posture| over all keyframes and "
    << "joints (mrad), *kf ok* = keyframes within tolerance, *min* = modelled teacher minutes. "
    << "Goals per run: **F** Q4 < Q1/2, **P** ratio < 11 %, **T** err ≤ tolerance "
    << "(count of runs meeting it).\n\n";
  for (const Profile& p : profiles) {
    s << "### Teacher `" << p.name << "` (tolerance " << fixed(p.tolerance * 1000.0, 0) << " mrad, "
      << p.keyframes.size() << " keyframes)\n\n";
    s << "| config | touches | taught | ratio % | corr % | Q1 % | Q4 % | err mrad | kf ok | min | "
         "F "
         "| P | T |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
    for (const Config& c : configs) {
      const auto cell = cell_rows(c.name, p.name);
      if (cell.empty()) continue;
      int f = 0, pr = 0, t = 0;
      for (const RunRow* r : cell) {
        const Goals g = goals_of(*r);
        f += g.falling;
        pr += g.below_papers;
        t += g.within_tolerance;
      }
      const std::string name = c.name == best ? "**" + c.name + "**" : c.name;
      s << "| " << name << " | "
        << pm(collect(cell, [](const RunRow& r) { return double(r.metrics.touches); }), 1) << " | "
        << pm(collect(cell, [](const RunRow& r) { return double(r.metrics.taught); }), 1) << " | "
        << pm(collect(cell, [](const RunRow& r) { return r.metrics.ratio; }), 1, 100.0) << " | "
        << pm(collect(cell, [](const RunRow& r) { return r.metrics.corrections_per_touch; }), 1,
              100.0)
        << " | "
        << pm(collect(cell, [](const RunRow& r) { return r.metrics.ratio_first_quarter; }), 1,
              100.0)
        << " | "
        << pm(collect(cell, [](const RunRow& r) { return r.metrics.ratio_last_quarter; }), 1, 100.0)
        << " | "
        << pm(collect(cell, [](const RunRow& r) { return r.metrics.final_error; }), 0, 1000.0)
        << " | "
        << fixed(collect(cell, [](const RunRow& r) { return double(r.metrics.keyframes_within); })
                     .mean,
                 1)
        << "/" << p.keyframes.size() << " | "
        << fixed(collect(cell, [](const RunRow& r) { return r.metrics.modelled_minutes; }).mean, 0)
        << " | " << f << "/" << cell.size() << " | " << pr << "/" << cell.size() << " | " << t
        << "/" << cell.size() << " |\n";
    }
    if (!rows.empty()) {
      const auto any = cell_rows(configs.front().name, p.name);
      if (!any.empty()) {
        s << "\nSetting every changed joint by sliders instead: "
          << fixed(any.front()->metrics.editor_minutes, 0) << " modelled minutes.\n";
      }
    }
    s << "\n";
  }
  s << "### All teachers\n\n| config | taught (sum of means) | touches (sum of means) | ratio % "
       "| runs with F | with P | with T |\n|---|---|---|---|---|---|---|\n";
  for (const Config& c : configs) {
    double taught = 0.0, touches = 0.0;
    int f = 0, pr = 0, t = 0, n = 0;
    for (const Profile& p : profiles) {
      const auto cell = cell_rows(c.name, p.name);
      if (cell.empty()) continue;
      taught += collect(cell, [](const RunRow& r) { return double(r.metrics.taught); }).mean;
      touches += collect(cell, [](const RunRow& r) { return double(r.metrics.touches); }).mean;
      for (const RunRow* r : cell) {
        const Goals g = goals_of(*r);
        f += g.falling;
        pr += g.below_papers;
        t += g.within_tolerance;
        ++n;
      }
    }
    if (n == 0) continue;
    const std::string name = c.name == best ? "**" + c.name + "**" : c.name;
    s << "| " << name << " | " << fixed(taught, 1) << " | " << fixed(touches, 1) << " | "
      << fixed(touches > 0 ? 100.0 * taught / touches : 0.0, 1) << " | " << f << "/" << n << " | "
      << pr << "/" << n << " | " << t << "/" << n << " |\n";
  }
  // A generated population (teach/population): teachers named <kind>-<seed>, summed by kind.
  std::vector<std::string> kinds;
  for (const Profile& p : profiles) {
    const std::string k = teacher_kind(p.name);
    if (!k.empty() && std::ranges::find(kinds, k) == kinds.end()) kinds.push_back(k);
  }
  if (!kinds.empty()) {
    s << "\n### By kind of teacher\n\nRuns of every teacher of a kind (`<kind>-<seed>`), mean "
         "over them; *corr < 11 %* and *ratio < 11 %* count runs; *≤ 0.3 naive*: teachers whose "
         "mean teachings are at most 0.3 × the naive kernel's; *new %*: touches that pressed a "
         "rule for the first time, which no learner can know yet (the protocol row knows them).\n\n"
         "| kind | config | runs | ratio % | corr % | new % | ratio < 11 % | corr < 11 % | F | T "
         "| ≤ 0.3 naive |\n"
         "|---|---|---|---|---|---|---|---|---|---|---|\n";
    for (const std::string& kind : kinds) {
      for (const Config& c : configs) {
        std::vector<const RunRow*> cell;
        int f = 0, t = 0, ratio_ok = 0, corr_ok = 0, teachers = 0, vs_naive = 0;
        for (const Profile& p : profiles) {
          if (teacher_kind(p.name) != kind) continue;
          const auto mine = cell_rows(c.name, p.name);
          if (mine.empty()) continue;
          cell.insert(cell.end(), mine.begin(), mine.end());
          const auto naive = cell_rows("naive", p.name);
          if (!naive.empty()) {
            ++teachers;
            const double a =
                collect(mine, [](const RunRow& r) { return double(r.metrics.taught); }).mean;
            const double b =
                collect(naive, [](const RunRow& r) { return double(r.metrics.taught); }).mean;
            vs_naive += a <= 0.3 * b ? 1 : 0;
          }
        }
        if (cell.empty()) continue;
        for (const RunRow* r : cell) {
          const Goals g = goals_of(*r);
          f += g.falling;
          t += g.within_tolerance;
          ratio_ok += g.below_papers;
          corr_ok += r->metrics.corrections_per_touch < kPapersRatio ? 1 : 0;
        }
        const std::size_t n = cell.size();
        const std::string name = c.name == best ? "**" + c.name + "**" : c.name;
        s << "| " << kind << " | " << name << " | " << n << " | "
          << fixed(collect(cell, [](const RunRow& r) { return r.metrics.ratio; }).mean * 100.0, 1)
          << " | "
          << fixed(collect(cell, [](const RunRow& r) { return r.metrics.corrections_per_touch; })
                           .mean *
                       100.0,
                   1)
          << " | "
          << fixed(collect(
                       cell,
                       [](const RunRow& r) {
                         return r.metrics.touches
                                    ? double(r.metrics.first_uses) / double(r.metrics.touches)
                                    : 0.0;
                       }).mean *
                       100.0,
                   1)
          << " | " << ratio_ok << "/" << n << " | " << corr_ok << "/" << n << " | " << f << "/" << n
          << " | " << t << "/" << n << " | "
          << (teachers ? std::to_string(vs_naive) + "/" + std::to_string(teachers) : "-") << " |\n";
      }
    }
  }
  // The best configuration against the plain naive kernel, teacher by teacher.
  s << "\n### `" << best << "` against `naive`\n\n| teacher | taught " << best
    << " | taught naive | ratio |\n|---|---|---|---|\n";
  for (const Profile& p : profiles) {
    const auto a = cell_rows(best, p.name);
    const auto b = cell_rows("naive", p.name);
    if (a.empty() || b.empty()) continue;
    const Stat sa = collect(a, [](const RunRow& r) { return double(r.metrics.taught); });
    const Stat sb = collect(b, [](const RunRow& r) { return double(r.metrics.taught); });
    s << "| " << p.name << " | " << pm(sa, 1) << " | " << pm(sb, 1) << " | "
      << (sb.mean > 0 ? fixed(sa.mean / sb.mean, 2) : "-") << " |\n";
  }
  return s.str();
}

std::vector<CurvePoint> learning_curves(const std::vector<RunRow>& rows, int bins) {
  // (config, teacher) -> per bin, one ratio per run.
  std::map<std::pair<std::string, std::string>, std::vector<std::vector<double>>> cells;
  std::vector<std::pair<std::string, std::string>> order;
  for (const RunRow& r : rows) {
    const auto key = std::make_pair(r.config, r.teacher);
    auto [it, inserted] = cells.try_emplace(key, static_cast<std::size_t>(bins));
    if (inserted) order.push_back(key);
    const std::size_t n = r.metrics.log.size();
    if (n == 0) continue;
    for (int b = 0; b < bins; ++b) {
      const std::size_t begin = n * static_cast<std::size_t>(b) / static_cast<std::size_t>(bins);
      const std::size_t end = n * static_cast<std::size_t>(b + 1) / static_cast<std::size_t>(bins);
      if (end > begin)
        it->second[static_cast<std::size_t>(b)].push_back(taught_ratio(r.metrics.log, begin, end));
    }
  }
  std::vector<CurvePoint> out;
  for (const auto& key : order) {
    const auto& per_bin = cells[key];
    for (int b = 0; b < bins; ++b) {
      const Stat s = stat(per_bin[static_cast<std::size_t>(b)]);
      out.push_back({key.first, key.second, 100.0 * (b + 1) / bins, s.mean, s.sd});
    }
  }
  return out;
}

std::string curves_csv(const std::vector<CurvePoint>& curves) {
  std::ostringstream s;
  s << "config,teacher,touch_percent,ratio_mean,ratio_sd\n";
  for (const CurvePoint& c : curves) {
    s << c.config << ',' << c.teacher << ',' << fixed(c.percent, 1) << ',' << fixed(c.mean, 4)
      << ',' << fixed(c.sd, 4) << '\n';
  }
  return s.str();
}

Result<std::string> curves_svg(const std::vector<CurvePoint>& curves, const std::string& teacher,
                               const std::vector<std::string>& configs) {
  analysis::LinePlot plot;
  plot.title = "Taught / touches over the session, teacher " + teacher;
  plot.x_label = "touches (% of the session)";
  plot.y_label = "taught / touches in each tenth";
  for (const std::string& config : configs) {
    analysis::Series series;
    series.name = config;
    for (const CurvePoint& c : curves) {
      if (c.teacher == teacher && c.config == config) {
        series.x.push_back(c.percent);
        series.y.push_back(c.mean);
      }
    }
    if (!series.x.empty()) plot.series.push_back(std::move(series));
  }
  analysis::Series papers;
  papers.name = "papers' session mean (96/868)";
  papers.x = {0.0, 100.0};
  papers.y = {kPapersRatio, kPapersRatio};
  plot.series.push_back(std::move(papers));
  return analysis::line_plot_svg(plot);
}

}  // namespace tbt::teach
