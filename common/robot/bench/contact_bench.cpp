// Cost of the interpreter's contact model per tactile frame (ContactModel::predict: forward
// kinematics, self-contact of every patch with its partner links, the statics of the soles),
// against its own forward kinematics as the baseline in the same run. Prints a Markdown table.
//
//   tbt_contact_bench [calls=20000]
//
// The interpreter calls predict once per tactile frame (200 Hz from the simulator, 1 kHz from a
// CAN FD board), so the last column is the share of a 1 kHz frame period.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "tbt/robot/contact_model.hpp"
#include "tbt/robot/description.hpp"

namespace {

using Clock = std::chrono::steady_clock;

struct Posture {
  const char* name;
  std::vector<std::pair<const char*, double>> joints;
};

template <class F>
double micros_per_call(int calls, F&& f) {
  f();  // warm
  const auto t0 = Clock::now();
  for (int i = 0; i < calls; ++i) f();
  return std::chrono::duration<double, std::micro>(Clock::now() - t0).count() / calls;
}

}  // namespace

int main(int argc, char** argv) {
  const int calls = argc > 1 ? std::atoi(argv[1]) : 20000;
  if (calls <= 0) {
    std::fprintf(stderr, "usage: tbt_contact_bench [calls > 0]\n");
    return 2;
  }
  auto d = tbt::robot::Description::load(TBT_DEFAULT_ROBOT);
  if (!d) {
    std::fprintf(stderr, "tbt_contact_bench: %s\n", d.error().message.c_str());
    return 1;
  }
  const tbt::robot::ContactModel model(*d);
  const std::vector<Posture> postures = {
      {"standing", {}},
      {"arm rolled in (palm on thigh)", {{"m17.lShR", -0.2}}},
      {"deep squat (thighs on calves)",
       {{"m06.lHipP", -1.2},
        {"m07.lKnee", 2.2},
        {"m08.lAnkP", -1.0},
        {"m12.rHipP", -1.2},
        {"m13.rKnee", 2.2},
        {"m14.rAnkP", -1.0}}},
  };
  const std::vector<float> skin(d->sensor_count(), 0.05f);
  tbt::robot::ExpectedContact out;
  std::printf("| posture | forward kinematics (µs) | predict (µs) | ratio | share of 1 ms |\n");
  std::printf("|---|---|---|---|---|\n");
  for (const auto& p : postures) {
    std::vector<double> q(d->motor_count(), 0.0);
    for (const auto& [name, v] : p.joints) {
      if (auto m = d->motor_index(name)) q[static_cast<std::size_t>(*m)] = v;
    }
    const Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
    volatile double sink = 0.0;
    const double fk = micros_per_call(calls, [&] {
      sink = sink + d->forward_kinematics(q, Eigen::Isometry3d::Identity())[3].translation().x();
    });
    const double predict = micros_per_call(calls, [&] {
      model.predict(q, up, skin, out);
      sink = sink + out.load;
    });
    std::printf("| %s | %.2f | %.2f | %.1f× | %.1f %% |\n", p.name, fk, predict, predict / fk,
                predict / 10.0);
  }
  return 0;
}
