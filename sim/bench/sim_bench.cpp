// Real-time factor of the simulator at a 1 kHz physics step, on one core, as a Markdown table.
//
// Configurations, each running the same workload (the robot standing, arms waving, a finger
// pressing the chest every half second), interleaved over several rounds so the machine's noise
// hits them alike; the median round is reported:
//   bare       btMultiBody of the same robot with the servos, no skin, no IMU, nothing published
//   +skin      the skin model (contacts -> patches, every step; readout at 1 kHz)
//   +skin+imu  and the IMU
//   full       skin + IMU + publishing on DDS at full rates (tactile 1 kHz, joints and IMU 500 Hz)
//              to a subscriber in this process
// The goal: full >= 10x real time, and full within +15 % of bare.
//
// Then several robots (a lab runs more than one): N worlds of skin + IMU stepped in turn on one
// thread (the cost of N robots on one core), and N threads of one world each (N tbt-sim processes,
// one per robot on its own domain, less DDS), against one world in the same run.
//
// Times are the stepping thread's CPU time (the machine is shared; wall time is also printed for
// the first table): the real-time factor is what one core gives.
//
// With MODEL arguments after the iterations (tbt::sim::parse_model's spelling: "classic",
// "default", "friction=1", "servo=legs,merge=0", ...), it compares those models instead: each bare
// and full, interleaved, against the first one's steps in the same run.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <string>
#include <thread>
#include <vector>

#include "tbt/dds/participant.hpp"
#include "tbt/dds/time.hpp"
#include "tbt/robot/description.hpp"
#include "tbt/sim/world.hpp"

namespace {

struct Config {
  const char* name;
  bool skin;
  bool imu;
  bool publish;
};

struct Publishers {
  std::unique_ptr<tbt::dds::Participant> pub, sub;
  std::unique_ptr<tbt::dds::Writer<std::remove_cvref_t<decltype(tbt::topics::kTactile)>>> tactile;
  std::unique_ptr<tbt::dds::Writer<std::remove_cvref_t<decltype(tbt::topics::kJointStates)>>>
      joints;
  std::unique_ptr<tbt::dds::Writer<std::remove_cvref_t<decltype(tbt::topics::kImu)>>> imu;
  std::unique_ptr<tbt::dds::Reader<std::remove_cvref_t<decltype(tbt::topics::kTactile)>>> tactile_r;
  std::unique_ptr<tbt::dds::Reader<std::remove_cvref_t<decltype(tbt::topics::kJointStates)>>>
      joints_r;
  std::unique_ptr<tbt::dds::Reader<std::remove_cvref_t<decltype(tbt::topics::kImu)>>> imu_r;
  std::atomic<std::uint64_t> received{0};
  tbt_msgs::msg::dds_::TactileFrame_ tactile_msg;
  sensor_msgs::msg::dds_::JointState_ joint_msg;
  sensor_msgs::msg::dds_::Imu_ imu_msg;
};

double thread_cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

struct Timing {
  double cpu = 0.0;   // s per step, this thread's CPU
  double wall = 0.0;  // s per step
};

std::unique_ptr<tbt::sim::World> make_world(const tbt::robot::Description& d, bool sensors,
                                            int iterations) {
  tbt::sim::WorldOptions o;
  o.skin = sensors;
  o.imu = sensors;
  o.solver_iterations = iterations;
  auto world = tbt::sim::World::create(d, o);
  if (!world) {
    std::fprintf(stderr, "%s\n", world.error().message.c_str());
    std::exit(1);
  }
  return std::move(*world);
}

// The workload's commands before step i: arms waving, a finger on the chest every half second.
// (Every 20 ms and 0.5 s of simulated time, whatever the physics step.)
void drive(const tbt::robot::Description& d, tbt::sim::World& w, int i, int chest) {
  const double step = w.options().step;
  const int every_20ms = std::max(1, static_cast<int>(std::lround(0.02 / step)));
  const int every_500ms = std::max(1, static_cast<int>(std::lround(0.5 / step)));
  if (i % every_20ms == 0) {
    for (std::size_t m = d.motor_count() - 6; m < d.motor_count(); ++m) {
      w.set_target(m, 0.4 * std::sin(w.time() * 3.0 + m));
    }
  }
  if (i % every_500ms == 0) w.touch_sensor(chest, 3.0, 0.2);
}

int chest_sensor(const tbt::robot::Description& d) {
  return d.sensor_index(d.sensors()[d.sensor_count() / 3].name).value_or(0);
}

// N robots with skin and IMU, each its own world, stepped in turn on this thread: CPU s per step
// of all of them.
double run_robots(const tbt::robot::Description& d, int robots, int steps, int iterations) {
  std::vector<std::unique_ptr<tbt::sim::World>> worlds;
  for (int r = 0; r < robots; ++r) worlds.push_back(make_world(d, true, iterations));
  const int chest = chest_sensor(d);
  for (auto& w : worlds) {
    for (int i = 0; i < 300; ++i) w->step();
  }
  const double c0 = thread_cpu_seconds();
  for (int i = 0; i < steps; ++i) {
    for (auto& w : worlds) {
      drive(d, *w, i, chest);
      w->step();
      w->update_skin();
    }
  }
  return (thread_cpu_seconds() - c0) / steps;
}

// N threads, one robot each (as N tbt-sim processes): wall s per step of the slowest, which is
// what keeps them all in real time on this machine's cores.
double run_threads(const tbt::robot::Description& d, int robots, int steps, int iterations) {
  std::vector<double> wall(robots);
  std::vector<std::thread> threads;
  for (int r = 0; r < robots; ++r) {
    threads.emplace_back([&, r] {
      auto w = make_world(d, true, iterations);
      const int chest = chest_sensor(d);
      for (int i = 0; i < 300; ++i) w->step();
      const auto t0 = std::chrono::steady_clock::now();
      for (int i = 0; i < steps; ++i) {
        drive(d, *w, i, chest);
        w->step();
        w->update_skin();
      }
      wall[r] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    });
  }
  for (auto& t : threads) t.join();
  return *std::max_element(wall.begin(), wall.end()) / steps;
}

Timing run(const tbt::robot::Description& d, const Config& c, int steps, tbt::sim::WorldOptions o,
           Publishers* pubs) {
  o.skin = c.skin;
  o.imu = c.imu;
  auto world = tbt::sim::World::create(d, o);
  if (!world) {
    std::fprintf(stderr, "%s\n", world.error().message.c_str());
    std::exit(1);
  }
  auto& w = **world;
  const int chest = chest_sensor(d);
  // Settle first: the measured part starts standing.
  for (int i = 0; i < 300; ++i) w.step();
  const auto t0 = std::chrono::steady_clock::now();
  const double c0 = thread_cpu_seconds();
  for (int i = 0; i < steps; ++i) {
    drive(d, w, i, chest);
    w.step();
    if (c.skin) w.update_skin();  // 1 kHz readout
    if (c.publish && pubs != nullptr) {
      auto& p = *pubs;
      const auto stamp = tbt::dds::to_stamp(w.time());
      p.tactile_msg.header().stamp(stamp);
      std::copy(w.skin().begin(), w.skin().end(), p.tactile_msg.pressure().begin());
      p.tactile->write(p.tactile_msg);
      if (i % 2 == 0) {
        p.joint_msg.header().stamp(stamp);
        for (std::size_t m = 0; m < d.motor_count(); ++m) {
          p.joint_msg.position()[m] = w.joint_position(m);
          p.joint_msg.velocity()[m] = w.joint_velocity(m);
          p.joint_msg.effort()[m] = w.joint_effort(m);
        }
        p.joints->write(p.joint_msg);
        p.imu_msg.header().stamp(stamp);
        p.imu_msg.linear_acceleration().z(w.imu().linear_acceleration.z());
        p.imu->write(p.imu_msg);
      }
    }
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return {(thread_cpu_seconds() - c0) / steps, wall / steps};
}

// Model variants (the model's cost options, sim/README.md), each bare and full, interleaved
// rounds, median; against the first variant's bare step in the same run. The real-time factor is
// simulated time per CPU second at each variant's own step.
int compare_models(const tbt::robot::Description& d, const std::vector<std::string>& specs,
                   const std::vector<tbt::sim::WorldOptions>& models, int steps, int rounds,
                   Publishers& pubs) {
  const Config bare{"bare", false, false, false};
  const Config full{"full", true, true, true};
  std::vector<std::vector<double>> bare_t(models.size()), full_t(models.size());
  for (int r = 0; r < rounds; ++r) {
    for (std::size_t m = 0; m < models.size(); ++m) {
      bare_t[m].push_back(run(d, bare, steps, models[m], &pubs).cpu);
      full_t[m].push_back(run(d, full, steps, models[m], &pubs).cpu);
    }
  }
  auto median = [](std::vector<double> t) {
    std::sort(t.begin(), t.end());
    return t[t.size() / 2];
  };
  std::printf("robot: %s; %d steps x %d rounds (median), CPU time of the stepping thread\n\n",
              d.name().c_str(), steps, rounds);
  std::printf(
      "| model | step | bare µs/step | full µs/step | full real-time factor | full vs bare | bare "
      "vs %s's bare | full vs %s's full |\n",
      specs[0].c_str(), specs[0].c_str());
  std::printf("|---|---:|---:|---:|---:|---:|---:|---:|\n");
  const double base_bare = median(bare_t[0]), base_full = median(full_t[0]);
  for (std::size_t m = 0; m < models.size(); ++m) {
    const double b = median(bare_t[m]), f = median(full_t[m]);
    std::printf("| %s | %g ms | %.1f | %.1f | %.1f× | %+.1f %% | %+.1f %% | %+.1f %% |\n",
                specs[m].c_str(), models[m].step * 1e3, b * 1e6, f * 1e6, models[m].step / f,
                (f / b - 1.0) * 100.0, (b / base_bare - 1.0) * 100.0,
                (f / base_full - 1.0) * 100.0);
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  const int steps = argc > 1 ? std::atoi(argv[1]) : 5000;
  const int rounds = argc > 2 ? std::atoi(argv[2]) : 5;
  const int iterations = argc > 3 ? std::atoi(argv[3]) : tbt::sim::WorldOptions{}.solver_iterations;
  // Model variants to compare (tbt::sim::parse_model's spelling), after the iterations.
  std::vector<std::string> model_specs;
  std::vector<tbt::sim::WorldOptions> models;
  for (int a = 4; a < argc; ++a) {
    tbt::sim::WorldOptions o;
    o.solver_iterations = iterations;
    if (const auto wrong = tbt::sim::parse_model(argv[a], o); !wrong.empty()) {
      std::fprintf(stderr, "model '%s': %s\n", argv[a], wrong.c_str());
      return 2;
    }
    model_specs.emplace_back(argv[a]);
    models.push_back(o);
  }
  auto d = tbt::robot::Description::load(TBT_DEFAULT_ROBOT);
  if (!d) {
    std::fprintf(stderr, "%s\n", d.error().message.c_str());
    return 1;
  }
  Publishers pubs;
  {
    tbt::dds::ParticipantOptions po;
    po.name = "bench-pub";
    auto pub = tbt::dds::Participant::create(po);
    po.name = "bench-sub";
    auto sub = tbt::dds::Participant::create(po);
    if (!pub || !sub) {
      std::fprintf(stderr, "cannot create DDS participants\n");
      return 1;
    }
    pubs.pub = std::move(*pub);
    pubs.sub = std::move(*sub);
    pubs.tactile = std::move(*pubs.pub->make_writer(tbt::topics::kTactile));
    pubs.joints = std::move(*pubs.pub->make_writer(tbt::topics::kJointStates));
    pubs.imu = std::move(*pubs.pub->make_writer(tbt::topics::kImu));
    auto count = [&pubs](const auto&, const auto&) {
      pubs.received.fetch_add(1, std::memory_order_relaxed);
    };
    pubs.tactile_r = std::move(*pubs.sub->make_reader(tbt::topics::kTactile, count));
    pubs.joints_r = std::move(*pubs.sub->make_reader(tbt::topics::kJointStates, count));
    pubs.imu_r = std::move(*pubs.sub->make_reader(tbt::topics::kImu, count));
    pubs.tactile->wait_for_matched(1, std::chrono::seconds(10));
    pubs.joints->wait_for_matched(1, std::chrono::seconds(10));
    pubs.imu->wait_for_matched(1, std::chrono::seconds(10));
    pubs.tactile_msg.pressure().resize(d->sensor_count());
    for (std::size_t m = 0; m < d->motor_count(); ++m)
      pubs.joint_msg.name().push_back(d->motor_joint(m).name);
    pubs.joint_msg.position().resize(d->motor_count());
    pubs.joint_msg.velocity().resize(d->motor_count());
    pubs.joint_msg.effort().resize(d->motor_count());
  }

  if (!models.empty()) return compare_models(*d, model_specs, models, steps, rounds, pubs);

  const std::vector<Config> configs = {{"bare btMultiBody (baseline)", false, false, false},
                                       {"+ skin", true, false, false},
                                       {"+ skin + IMU", true, true, false},
                                       {"full: skin + IMU + DDS publishing", true, true, true}};
  auto median = [](std::vector<double> t) {
    std::sort(t.begin(), t.end());
    return t[t.size() / 2];
  };
  std::vector<std::vector<double>> times(configs.size()), walls(configs.size());
  for (int r = 0; r < rounds; ++r) {
    for (std::size_t c = 0; c < configs.size(); ++c) {
      tbt::sim::WorldOptions o;
      o.solver_iterations = iterations;
      const Timing t = run(*d, configs[c], steps, o, &pubs);
      times[c].push_back(t.cpu);
      walls[c].push_back(t.wall);
    }
  }
  std::vector<double> med, med_wall;
  for (std::size_t c = 0; c < configs.size(); ++c) {
    med.push_back(median(times[c]));
    med_wall.push_back(median(walls[c]));
  }
  std::printf(
      "robot: %s, %zu motors, %zu sensors; 1 kHz step, %d solver iterations; %d steps x %d rounds "
      "(median)\n\n",
      d->name().c_str(), d->motor_count(), d->sensor_count(), iterations, steps, rounds);
  std::printf(
      "| configuration | µs/step | steps/s | real-time factor | vs bare | wall µs/step |\n");
  std::printf("|---|---:|---:|---:|---:|---:|\n");
  for (std::size_t c = 0; c < configs.size(); ++c) {
    std::printf("| %s | %.1f | %.0f | %.1f× | %+.1f %% | %.1f |\n", configs[c].name, med[c] * 1e6,
                1.0 / med[c], 0.001 / med[c], (med[c] / med[0] - 1.0) * 100.0, med_wall[c] * 1e6);
  }
  std::printf("\nshare of the full step spent in the skin model: %.1f %%\n",
              (med[1] - med[0]) / med[3] * 100.0);
  std::printf("samples received by the subscriber: %llu\n",
              static_cast<unsigned long long>(pubs.received.load()));

  // Several robots, skin + IMU each (no publishing), interleaved rounds, median.
  const std::vector<int> counts = {1, 2, 4, 8};
  std::vector<std::vector<double>> one_core(counts.size()), parallel(counts.size());
  const int robot_steps = std::max(1, steps / 2);
  for (int r = 0; r < rounds; ++r) {
    for (std::size_t n = 0; n < counts.size(); ++n) {
      one_core[n].push_back(run_robots(*d, counts[n], robot_steps, iterations));
      parallel[n].push_back(run_threads(*d, counts[n], robot_steps, iterations));
    }
  }
  const unsigned cores = std::thread::hardware_concurrency();
  std::printf(
      "\nseveral robots, skin + IMU each; one core: N worlds stepped in turn on one thread "
      "(CPU time); %u cores: one thread per robot (wall time of the slowest)\n\n",
      cores);
  std::printf(
      "| robots | µs/step total (one core) | per robot | real-time factor (one core) | per robot "
      "vs one | wall µs/step, a thread each | real-time factor, a thread each |\n");
  std::printf("|---:|---:|---:|---:|---:|---:|---:|\n");
  const double single = median(one_core[0]);
  for (std::size_t n = 0; n < counts.size(); ++n) {
    const double total = median(one_core[n]);
    const double per = total / counts[n];
    const double threads = median(parallel[n]);
    std::printf("| %d | %.1f | %.1f | %.1f× | %+.1f %% | %.1f | %.1f× |\n", counts[n], total * 1e6,
                per * 1e6, 0.001 / total, (per / single - 1.0) * 100.0, threads * 1e6,
                0.001 / threads);
  }
  return 0;
}
