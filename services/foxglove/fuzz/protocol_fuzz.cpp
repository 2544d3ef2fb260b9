// libFuzzer target: any bytes as a client's text frame and as its binary frame. Nothing may
// crash, and what parses keeps within the protocol's bounds.
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>
#include <variant>

#include "protocol.hpp"

namespace fg = tbt::foxglove;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  auto op = fg::parse_client_text(text);
  if (op) {
    if (const auto* s = std::get_if<fg::SubscribeOp>(&*op)) {
      if (s->subscriptions.empty() || s->subscriptions.size() > fg::kMaxEntriesPerMessage)
        std::abort();
    } else if (const auto* a = std::get_if<fg::AdvertiseOp>(&*op)) {
      if (a->channels.empty() || a->channels.size() > fg::kMaxEntriesPerMessage) std::abort();
      for (const auto& c : a->channels) {
        if (c.topic.size() > fg::kMaxNameBytes || c.schema_name.size() > fg::kMaxNameBytes)
          std::abort();
      }
    } else if (const auto* u = std::get_if<fg::UnsubscribeOp>(&*op)) {
      if (u->subscription_ids.empty() || u->subscription_ids.size() > fg::kMaxEntriesPerMessage)
        std::abort();
    }
  } else {
    // The refusal goes back to the client as a status message: it must serialize.
    (void)fg::status(fg::StatusLevel::kError, op.error().message);
  }
  auto bin = fg::parse_client_binary({data, size});
  if (bin && (size < 5 || bin->payload.size() != size - 5)) std::abort();
  return 0;
}
