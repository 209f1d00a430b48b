// SPDX-License-Identifier: MIT
//
// The offline retarget with contacts: a whole clip through the kernel and then the same ContactsPass a
// live output runs, frame by frame, on the frame times the player sends (frame f at
// round(f * frame_time) ns), so `animera retarget` equals what the server sends for the played clip.
#pragma once

#include "contacts/contacts_pass.h"
#include "rig/motion.h"
#include "rig/retarget_clip.h"

namespace animera::contacts {

// The instant of frame `f` of a clip with this frame time, as tools::Play stamps it (from its start).
int64_t FrameTimeNs(size_t f, double frame_time);

// RetargetClip, then `contacts` (when not null) on each frame; `contacts` starts from Reset.
Motion RetargetClipWithContacts(const Retarget& retarget, ContactsPass* contacts, const Motion& source,
                                const Progress& progress = {});

}  // namespace animera::contacts
