// SPDX-License-Identifier: MIT
//
// The senders or actors a decoder follows, bounded: at most `capacity` at once, and one silent for
// `timeout_ns` makes room for a newcomer, so a flood of invented senders cannot grow the decoder's
// state or lock a real performer out for longer than the timeout. Each slot gets a fresh random
// session when made (a sender seen again after it was evicted is a restart, as protocols/sequence.h
// wants). Making a slot allocates (once per performer); finding one does not.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

namespace animera {

// A random, non-zero session number.
uint64_t NewSession();

template <typename Key, typename State>
class SourceSlots {
 public:
  struct Slot {
    Key key;
    uint64_t session = 0;
    uint64_t last_seen_ns = 0;
    State state;
  };

  SourceSlots(size_t capacity, uint64_t timeout_ns) : capacity_(capacity), timeout_ns_(timeout_ns) {}

  // The slot of `key`, its last_seen_ns set to now_ns; null when there is none.
  Slot* Find(const Key& key, uint64_t now_ns) {
    for (auto& s : slots_) {
      if (s->key == key) {
        s->last_seen_ns = now_ns;
        return s.get();
      }
    }
    return nullptr;
  }

  // Find, or a new slot for `key` (in place of the longest-silent one past the timeout when full);
  // null when every slot is taken and none has been silent that long. `made` tells which.
  Slot* FindOrMake(const Key& key, uint64_t now_ns, bool& made) {
    made = false;
    if (Slot* s = Find(key, now_ns)) return s;
    std::unique_ptr<Slot>* room = nullptr;
    if (slots_.size() < capacity_) {
      room = &slots_.emplace_back();
    } else {
      for (auto& s : slots_) {
        if (now_ns - s->last_seen_ns > timeout_ns_ && (room == nullptr || s->last_seen_ns < (*room)->last_seen_ns)) room = &s;
      }
      if (room == nullptr) return nullptr;
    }
    *room = std::make_unique<Slot>(Slot{key, NewSession(), now_ns, State{}});
    made = true;
    return room->get();
  }

  // Every slot, for summaries; the order is the order they were made in, evictions aside.
  const std::vector<std::unique_ptr<Slot>>& slots() const { return slots_; }

 private:
  size_t capacity_;
  uint64_t timeout_ns_;
  std::vector<std::unique_ptr<Slot>> slots_;
};

}  // namespace animera
