// SPDX-License-Identifier: MIT
#include "protocols/xsens/sample.h"

namespace animera::xsens {
namespace {

bool SameSample(const Header& a, const Header& b) {
  return a.sample == b.sample && a.type == b.type && a.body == b.body && a.props == b.props && a.fingers == b.fingers;
}

}  // namespace

SampleAssembler::SampleAssembler(size_t capacity) : capacity_(capacity), buffer_(capacity * kPoseItemSize) {}

bool SampleAssembler::Abandon() {
  const bool was = in_progress_;
  in_progress_ = false;
  return was;
}

SampleAssembler::Step SampleAssembler::Add(const Header& h, std::span<const uint8_t> payload) {
  Step step;
  if (h.part == 0) {
    step.abandoned = Abandon();
    if (h.last) {
      // A whole sample, the usual case: its items are read where they lie.
      step.state = Step::State::kComplete;
      step.first = h;
      step.items = payload;
      step.item_count = h.items;
      return step;
    }
    first_ = h;
    next_part_ = 0;
    items_ = 0;
    in_progress_ = true;
  } else if (!in_progress_ || h.part != next_part_ || !SameSample(h, first_)) {
    step.abandoned = Abandon();
    step.state = Step::State::kRefused;
    return step;
  }
  if (items_ + h.items > capacity_) {
    // More segments than any character has.
    const bool under_way = Abandon() && h.part != 0;  // a sample that begins so was never under way
    step.abandoned = step.abandoned || under_way;
    step.state = Step::State::kRefused;
    step.overflow = true;
    return step;
  }
  std::copy(payload.begin(), payload.end(), buffer_.begin() + static_cast<std::ptrdiff_t>(items_ * kPoseItemSize));
  items_ += h.items;
  ++next_part_;
  if (!h.last) return step;
  in_progress_ = false;
  step.state = Step::State::kComplete;
  step.first = first_;
  step.items = std::span<const uint8_t>(buffer_).first(items_ * kPoseItemSize);
  step.item_count = items_;
  return step;
}

}  // namespace animera::xsens
