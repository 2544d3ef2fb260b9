#pragma once
// A recorded message is checked whole before it is played: it must decode as its topic's type
// (Fast CDR refuses a bool byte of 2, a sequence longer than the message, ...; it throws for some
// of these, which play did not catch) and its values must be plausible (the rules are in
// message_check.cpp and services/recorder/README.md). Nothing that fails either is published.
#include <cstring>
#include <exception>
#include <span>
#include <string>

#include <fastcdr/exceptions/Exception.h>
#include <fastdds/rtps/common/SerializedPayload.h>

#include "sensor_msgs.h"
#include "std_msgs.h"
#include "tbt/core/error.hpp"
#include "tbt_msgs.h"

namespace tbt::recorder {

// The encapsulation header the recorder writes: plain CDR, big or little endian (00 00 / 00 01).
// XCDR2, parameter lists and anything else are refused before Fast CDR sees them.
Result<void> check_encapsulation(std::span<const std::uint8_t> cdr);

// `cdr` (encapsulation header first) into `sample`, with every exception of the deserializer
// turned into the error (what Fast CDR said). `sample` is unspecified after an error.
template <class PubSubType, class Type>
Result<void> decode_cdr(std::span<const std::uint8_t> cdr, Type& sample) {
  if (auto r = check_encapsulation(cdr); !r) return r;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(static_cast<std::uint32_t>(cdr.size()));
  if (!cdr.empty()) std::memcpy(payload.data, cdr.data(), cdr.size());
  payload.length = static_cast<std::uint32_t>(cdr.size());
  PubSubType ps;
  try {
    if (!ps.deserialize(&payload, &sample))
      return make_error("it ends before its sample does (a length past the message)");
  } catch (const eprosima::fastcdr::exception::Exception& e) {
    return make_error(std::string("it does not decode: ") + e.what());
  } catch (const std::exception& e) {
    return make_error(std::string("it does not decode: ") + e.what());
  }
  return {};
}

// Plausibility of a decoded sample, per type. Every float is finite and every string valid UTF-8;
// a joint command also passes the robot side's own check (common/robot_io check_command), but for
// the joints it names, which are the robot's to know.
Result<void> check_values(const sensor_msgs::msg::dds_::JointState_& m);
Result<void> check_values(const sensor_msgs::msg::dds_::Imu_& m);
Result<void> check_values(const tbt_msgs::msg::dds_::TactileFrame_& m);
Result<void> check_values(const tbt_msgs::msg::dds_::Pedal_& m);
Result<void> check_values(const tbt_msgs::msg::dds_::JointCommand_& m);
Result<void> check_values(const tbt_msgs::msg::dds_::Interpretation_& m);
Result<void> check_values(const tbt_msgs::msg::dds_::TeachRequest_& m);
Result<void> check_values(const tbt_msgs::msg::dds_::TeachingExample_& m);
Result<void> check_values(const tbt_msgs::msg::dds_::ExampleEdit_& m);
Result<void> check_values(const tbt_msgs::msg::dds_::Motion_& m);
Result<void> check_values(const tbt_msgs::msg::dds_::EditorState_& m);
Result<void> check_values(const tbt_msgs::msg::dds_::TouchStimulus_& m);
Result<void> check_values(const tbt_msgs::msg::dds_::SimControl_& m);
Result<void> check_values(const tbt_msgs::msg::dds_::Diagnostics_& m);
Result<void> check_values(const std_msgs::msg::dds_::String_& m);
Result<void> check_values(const tbt_msgs::msg::dds_::SkinDescription_& m);
Result<void> check_values(const tbt_msgs::msg::dds_::CogState_& m);

// Both: what play and info ask of every message.
template <class PubSubType, class Type>
Result<void> check_message(std::span<const std::uint8_t> cdr, Type& sample) {
  if (auto r = decode_cdr<PubSubType>(cdr, sample); !r) return r;
  return check_values(sample);
}

}  // namespace tbt::recorder
