// SPDX-License-Identifier: MIT
//
// The options every command that builds a retarget shares (--map, --preset, --no-align, --source-axes,
// --target-axes, --root-scale, --isa, --contacts, --contact-blend), turned into a joint map and a retarget; and how the commands
// load a character file's clip (--clip) and skin (--skin).
#pragma once

#include <string>
#include <vector>

#include "base/result.h"
#include "cli/args.h"
#include "contacts/contacts_pass.h"
#include "io/formats.h"
#include "rig/joint_map.h"
#include "rig/retarget_builder.h"

namespace animera::cli {

// The option specs, to append to a command's own.
std::vector<OptionSpec> RetargetOptionSpecs();
// Their help text, one option per line.
std::string RetargetOptionsHelp();

struct RetargetSetup {
  JointMap map;
  Retarget retarget;
  std::unique_ptr<contacts::ContactsPass> contacts;  // --contacts on
};
Result<RetargetSetup> SetUpRetarget(const Args& args, const Skeleton& source, const Skeleton& target);

// A character file with its clip: the one named `clip` (empty: the file's first) and the skin named
// `skin` (empty: the file's only one). A clip the file does not have is an error that lists the clips
// it has, whichever format read it: "walk.glb: has no clip named 'run' (clips: 'idle', 'walk')".
Result<CharacterFile> LoadClip(const std::string& path, const std::string& clip, const std::string& skin);
// The clips of a file for messages: "'idle', 'walk'", "one unnamed clip" (BVH), "none".
std::string ClipList(const std::vector<std::string>& clips);
// What to call the clip LoadClip read: its name, or the file's name without directory and extension
// when the clip has none (BVH).
std::string ClipName(const CharacterFile& file, const std::string& clip);

}  // namespace animera::cli
