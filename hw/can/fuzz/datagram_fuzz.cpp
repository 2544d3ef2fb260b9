// libFuzzer target: the CAN-over-UDP datagram parser and the anti-replay window
// (tbt/can/udp_datagram.hpp; input format in datagram_fuzz_input.hpp). Beyond "no crash, no
// sanitizer report" it checks, for every input:
//   - a datagram the parser accepts has 1..32 frames, each one a frame the bus can carry (id
//     within 11 or 29 bits, a classic or FD length), and encodes again to exactly the same bytes;
//   - a refused one yields no frame, and its reason has a non-empty printable ASCII name;
//   - the window never accepts the same (nonce, sequence) twice, unless that session was left
//     more than kRetiredSessions sessions ago (its bounded memory, PROTOCOL.md §9); a refusal
//     changes nothing; a fresh session, or a number above the highest, is always accepted; one
//     datagram never counts more than kSize + kMaxCountedGap as lost.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <set>
#include <utility>
#include <vector>

#include "datagram_fuzz_input.hpp"
#include "tbt/can/udp_datagram.hpp"

namespace {

using namespace tbt::can;
using namespace tbt::can::udp;

void check(bool ok, const char* what) {
  if (!ok) {
    std::fprintf(stderr, "datagram_fuzz: check failed: %s\n", what);
    std::abort();
  }
}

class Reader {
 public:
  Reader(const std::uint8_t* data, std::size_t size) : data_(data), size_(size) {}
  bool done() const { return at_ >= size_; }
  std::uint8_t take() { return at_ < size_ ? data_[at_++] : 0; }
  std::uint64_t take_le(int bytes) {
    std::uint64_t v = 0;
    for (int i = 0; i < bytes; ++i) v |= std::uint64_t{take()} << (8 * i);
    return v;
  }
  // Up to n bytes from the input, as they are.
  std::pair<const std::uint8_t*, std::size_t> take_bytes(std::size_t n) {
    const std::size_t k = n < size_ - at_ ? n : size_ - at_;
    const std::uint8_t* p = data_ + at_;
    at_ += k;
    return {p, k};
  }

 private:
  const std::uint8_t* data_;
  std::size_t size_;
  std::size_t at_ = 0;
};

// What the window has accepted, and when each session was left: the oracle for "never twice".
class Model {
 public:
  explicit Model(ReplayWindow& w) : w_(w) {}

  void offer(std::uint64_t nonce, std::uint64_t seq) {
    const bool had = w_.has_session();
    const std::uint64_t nonce0 = w_.nonce(), highest0 = w_.highest(), sessions0 = w_.sessions();
    // Whatever came before, a session the window does not remember, or a number above the
    // highest of the current one, is accepted.
    const bool must =
        !had || (nonce != nonce0 && !remembered(nonce)) || (nonce == nonce0 && seq > highest0);
    const ReplayWindow::Outcome o = w_.accept(nonce, seq);
    check(o.lost <= ReplayWindow::kSize + ReplayWindow::kMaxCountedGap, "bounded loss count");
    check(std::strlen(to_string(o.verdict)) > 0, "a verdict has a name");
    if (must) check(accepted(o.verdict), "a fresh session or a newer number is accepted");
    if (!accepted(o.verdict)) {
      check(o.lost == 0, "a refusal counts no loss");
      check(w_.has_session() == had && w_.nonce() == nonce0 && w_.highest() == highest0 &&
                w_.sessions() == sessions0,
            "a refusal changes nothing");
      if (o.verdict == ReplayVerdict::kStaleSession) {
        check(had && nonce != nonce0 && remembered(nonce), "stale means a session left");
      } else {
        check(had && nonce == nonce0, "duplicate / too old only within the current session");
      }
      return;
    }
    // Accepted: never before, unless its session was forgotten.
    const auto key = std::make_pair(nonce, seq);
    if (seen_.count(key) != 0) {
      check(nonce != nonce0 && !remembered(nonce), "the same (nonce, sequence) accepted twice");
    }
    if (o.verdict == ReplayVerdict::kNewSession) {
      check(!had || nonce != nonce0, "a new session has a new nonce");
      check(w_.sessions() == sessions0 + 1, "sessions counted");
      forget(nonce);                       // a forgotten session's history starts again
      if (had) left_[nonce0] = sessions0;  // left when the counter stood here
    } else {
      check(had && nonce == nonce0, "accepted within the session");
      check(w_.sessions() == sessions0, "no new session");
    }
    check(w_.nonce() == nonce, "the session is the datagram's");
    const bool newest = o.verdict == ReplayVerdict::kNewSession || seq > highest0;
    check(w_.highest() == (newest ? seq : highest0), "highest follows the newest");
    seen_.insert(key);
  }

 private:
  // Left within the last kRetiredSessions sessions: the window still refuses it.
  bool remembered(std::uint64_t nonce) const {
    const auto left = left_.find(nonce);
    return left != left_.end() && w_.sessions() - left->second <= ReplayWindow::kRetiredSessions;
  }
  void forget(std::uint64_t nonce) {
    left_.erase(nonce);
    for (auto it = seen_.lower_bound({nonce, 0}); it != seen_.end() && it->first == nonce;)
      it = seen_.erase(it);
  }

  ReplayWindow& w_;
  std::set<std::pair<std::uint64_t, std::uint64_t>> seen_;
  std::map<std::uint64_t, std::uint64_t> left_;  // nonce -> sessions() when it was left
};

void parse_checked(const std::uint8_t* bytes, std::size_t n, Model& m) {
  Datagram d;
  const DatagramError e = parse_datagram(std::span<const std::uint8_t>(bytes, n), d);
  if (e != DatagramError::kNone) {
    check(d.count == 0, "a refused datagram yields no frame");
    const char* name = to_string(e);
    check(std::strlen(name) > 0 && std::strcmp(name, "unknown") != 0, "a refusal has a reason");
    for (const char* c = name; *c != 0; ++c) check(*c > 0x20 && *c < 0x7f, "printable reason");
    return;
  }
  check(d.count >= 1 && d.count <= kMaxFramesPerDatagram, "frame count in range");
  check(d.version == kVersion, "accepted only in this version");
  for (std::size_t i = 0; i < d.count; ++i) {
    const Frame& f = d.frames[i];
    check(f.id <= (f.extended ? 0x1FFFFFFFu : kMaxStandardId), "id in range");
    check(f.fd ? is_valid_fd_len(f.len) : f.len <= kClassicMaxLen, "length valid");
  }
  std::vector<std::uint8_t> again(kMaxDatagramLen);
  const std::size_t k =
      encode_datagram(d.nonce, d.seq, std::span<const Frame>(d.frames.data(), d.count), again);
  check(k == n, "re-encodes to the same length");
  check(std::memcmp(again.data(), bytes, n) == 0, "re-encodes to the same bytes");
  m.offer(d.nonce, d.seq);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  Reader in(data, size);
  ReplayWindow window;
  Model model(window);
  while (!in.done()) {
    const std::uint8_t op = in.take();
    if ((op & 1) == 0) {
      const std::size_t len = in.take_le(2) % (kMaxDatagramLen + 2);
      const auto [p, n] = in.take_bytes(len);
      parse_checked(p, n, model);
      continue;
    }
    const std::uint64_t nonce = fuzz::nonce_of(in.take());
    std::uint64_t seq = 0;
    switch ((op >> 1) & 3) {
      case 0:
        seq = in.take();
        break;
      case 1: {
        const auto delta = static_cast<std::int16_t>(static_cast<std::uint16_t>(in.take_le(2)));
        seq = window.highest() + static_cast<std::uint64_t>(static_cast<std::int64_t>(delta));
        break;
      }
      case 2:
        seq = kLastSeq - in.take();
        break;
      default:
        seq = in.take_le(8);
        break;
    }
    model.offer(nonce, seq);
  }
  return 0;
}
