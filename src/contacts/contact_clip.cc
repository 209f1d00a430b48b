// SPDX-License-Identifier: MIT
#include "contacts/contact_clip.h"

#include <cmath>

namespace animera::contacts {

int64_t FrameTimeNs(size_t f, double frame_time) {
  return std::llround(static_cast<double>(f) * (frame_time * 1e9));
}

Motion RetargetClipWithContacts(const Retarget& retarget, ContactsPass* contacts, const Motion& source,
                                const Progress& progress) {
  Motion out = RetargetClip(retarget, source, progress);
  if (contacts == nullptr) return out;
  contacts->Reset();
  for (size_t f = 0; f < out.frame_count(); ++f) {
    out.root_positions[f] = contacts->Run(source.Frame(f), source.root_positions[f], FrameTimeNs(f, source.frame_time),
                                          out.Frame(f), out.root_positions[f]);
  }
  return out;
}

}  // namespace animera::contacts
