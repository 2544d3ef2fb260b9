#pragma once
// Conversion from the examples database's record (tbt::examples::Record) to an analysis Example.
// Header-only so that tbt::analysis does not depend on SQLite; a user of this header links
// tbt::examples_db anyway to read the records.
#include <vector>

#include "tbt/analysis/example.hpp"
#include "tbt/examples/database.hpp"

namespace tbt::analysis {

// The change is what the teacher showed (`shown`: the meaning of the touch), not what the kernel
// stored (a residual, under that configuration). The posture is the context's first m values
// (the context is joint angles then orientation, common/interp/README.md, "Context").
inline Example to_example(const examples::Record& record) {
  Example e;
  e.touch.assign(record.touch.begin(), record.touch.end());
  e.change = record.shown;
  const std::size_t m = record.shown.size();
  if (record.context.size() >= m) {  // else the posture is unknown (left empty)
    e.posture.assign(record.context.begin(), record.context.begin() + static_cast<long>(m));
  }
  e.user = record.user;
  e.time = record.time;
  e.motion = record.motion;
  e.keyframe = record.keyframe;
  return e;
}

inline std::vector<Example> to_examples(const std::vector<examples::Record>& records) {
  std::vector<Example> out;
  out.reserve(records.size());
  for (const examples::Record& r : records) out.push_back(to_example(r));
  return out;
}

}  // namespace tbt::analysis
