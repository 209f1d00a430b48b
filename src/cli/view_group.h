// SPDX-License-Identifier: MIT
//
// `animera view --listen GROUP:PORT`: the viewer on the frames a server's multicast destination sends,
// joined as client::Subscriber::Join does, instead of a file played into a server of its own.
#pragma once

#include <string>
#include <vector>

namespace animera::cli {

// Whether `view`'s arguments ask for a group (--listen).
bool ListensToAGroup(const std::vector<std::string>& arguments);

// Joins the group, names its frames' skeleton by --character (the character the destination sends),
// feeds each frame as a source stream into a server of its own on loopback, retargeted onto each of
// --targets (none by default), and serves the viewer on it. Runs until SIGINT or --seconds.
int RunViewGroup(const std::vector<std::string>& arguments);

}  // namespace animera::cli
