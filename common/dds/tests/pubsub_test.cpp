#include <gtest/gtest.h>

#include <condition_variable>
#include <mutex>
#include <optional>
#include <thread>

#include "tbt/dds/participant.hpp"
#include "tbt/dds/time.hpp"

namespace {

// Two participants in one process (as two processes would be) exchange a tactile frame over the
// shipped profiles; the sample arrives whole and in order.
TEST(PubSub, TactileFrameArrivesWhole) {
  tbt::dds::ParticipantOptions o;
  o.name = "pub";
  auto pub = tbt::dds::Participant::create(o);
  ASSERT_TRUE(pub) << pub.error().message;
  o.name = "sub";
  auto sub = tbt::dds::Participant::create(o);
  ASSERT_TRUE(sub) << sub.error().message;

  std::mutex m;
  std::condition_variable cv;
  std::vector<float> got;
  uint64_t seq = 0;
  auto reader = (*sub)->make_reader(tbt::topics::kTactile,
                                    [&](const tbt_msgs::msg::dds_::TactileFrame_& f, const auto&) {
                                      std::lock_guard<std::mutex> l(m);
                                      got = f.pressure();
                                      seq = f.seq();
                                      cv.notify_all();
                                    });
  ASSERT_TRUE(reader) << reader.error().message;
  auto writer = (*pub)->make_writer(tbt::topics::kTactile);
  ASSERT_TRUE(writer) << writer.error().message;
  ASSERT_TRUE((*writer)->wait_for_matched(1, std::chrono::seconds(10)));

  tbt_msgs::msg::dds_::TactileFrame_ f;
  f.seq(42);
  for (int i = 0; i < 90; ++i) f.pressure().push_back(i / 100.0f);
  f.header().stamp(tbt::dds::stamp_now());
  // Best effort: repeat until one arrives, bounded.
  std::unique_lock<std::mutex> l(m);
  for (int i = 0; i < 50 && got.empty(); ++i) {
    l.unlock();
    (*writer)->write(f);
    l.lock();
    cv.wait_for(l, std::chrono::milliseconds(100), [&] { return !got.empty(); });
  }
  ASSERT_EQ(got.size(), 90u);
  EXPECT_EQ(seq, 42u);
  EXPECT_FLOAT_EQ(got[89], 0.89f);
}

// A writer tells which processes read it, by participant: a restarted peer is a new participant,
// and a reader gone is gone from the list; a sample names the participant that wrote it.
TEST(PubSub, AWriterKnowsWhichParticipantsReadIt) {
  tbt::dds::ParticipantOptions o;
  o.name = "pub";
  auto pub = tbt::dds::Participant::create(o).value();
  o.name = "a";
  auto a = tbt::dds::Participant::create(o).value();
  o.name = "b";
  auto b = tbt::dds::Participant::create(o).value();
  ASSERT_NE(a->key(), b->key());
  std::mutex m;
  std::condition_variable cv;
  std::optional<tbt::dds::ParticipantKey> from;
  auto reader = a->make_reader(tbt::topics::kPedal,
                               [&](const tbt_msgs::msg::dds_::Pedal_&, const auto& info) {
                                 std::lock_guard<std::mutex> l(m);
                                 from = tbt::dds::participant_of(info);
                                 cv.notify_all();
                               });
  ASSERT_TRUE(reader) << reader.error().message;
  auto writer = pub->make_writer(tbt::topics::kPedal).value();
  ASSERT_TRUE(writer->wait_for_matched_in(a->key(), std::chrono::seconds(10)));
  EXPECT_FALSE(writer->matched_in(b->key())) << "b has no reader";
  EXPECT_FALSE(writer->matched_in(pub->key()));

  tbt_msgs::msg::dds_::Pedal_ p;
  p.pressed(true);
  ASSERT_TRUE(writer->write(p));
  {
    std::unique_lock<std::mutex> l(m);
    ASSERT_TRUE(cv.wait_for(l, std::chrono::seconds(10), [&] { return from.has_value(); }));
    EXPECT_EQ(*from, pub->key());
  }
  reader->reset();
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (writer->matched_in(a->key()) && std::chrono::steady_clock::now() < end)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  EXPECT_FALSE(writer->matched_in(a->key())) << "a's reader was deleted";
}

}  // namespace

#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

namespace {

// The shipped profiles keep a process on loopback: every UDP socket this process opens is bound
// to 127.0.0.1 (nothing reaches another interface unless an operator picks another profile).
TEST(PubSub, ShippedProfilesBindOnlyLoopback) {
  tbt::dds::ParticipantOptions o;
  o.name = "loopback-check";
  auto p = tbt::dds::Participant::create(o);
  ASSERT_TRUE(p) << p.error().message;
  auto w = (*p)->make_writer(tbt::topics::kTactile);
  ASSERT_TRUE(w);
  std::set<std::string> ours;  // socket inodes of this process
  for (const auto& fd : std::filesystem::directory_iterator("/proc/self/fd")) {
    std::error_code ec;
    auto target = std::filesystem::read_symlink(fd.path(), ec).string();
    if (target.rfind("socket:[", 0) == 0) ours.insert(target.substr(8, target.size() - 9));
  }
  std::ifstream udp("/proc/self/net/udp");
  std::string line;
  std::getline(udp, line);  // header
  int checked = 0;
  while (std::getline(udp, line)) {
    std::istringstream in(line);
    std::string slot, local, remote, state, queues, timer, retr, uid, timeout, inode;
    in >> slot >> local >> remote >> state >> queues >> timer >> retr >> uid >> timeout >> inode;
    if (!ours.count(inode)) continue;
    ++checked;
    // Little-endian hex: 0100007F is 127.0.0.1.
    EXPECT_EQ(local.substr(0, 8), "0100007F") << "a UDP socket bound to " << local;
  }
  EXPECT_GT(checked, 0) << "no UDP socket found: the check saw nothing";
}

// No shared memory: the shipped profiles carry the bus over loopback UDP (with their unicast
// locators Fast DDS never sent data through shared memory, and each process's segment stayed in
// /dev/shm when it was killed). A participant with a writer and a reader maps no Fast DDS segment.
TEST(PubSub, ShippedProfilesUseNoSharedMemory) {
  tbt::dds::ParticipantOptions o;
  o.name = "no-shm-check";
  auto p = tbt::dds::Participant::create(o);
  ASSERT_TRUE(p) << p.error().message;
  auto w = (*p)->make_writer(tbt::topics::kTactile);
  auto r = (*p)->make_reader(tbt::topics::kTactile, [](const auto&, const auto&) {});
  ASSERT_TRUE(w && r);
  std::ifstream maps("/proc/self/maps");
  int mapped = 0;
  for (std::string line; std::getline(maps, line);) {
    if (line.find("/dev/shm/") != std::string::npos) {
      ++mapped;
      ADD_FAILURE() << "mapped: " << line;
    }
  }
  EXPECT_EQ(mapped, 0);
}

}  // namespace
