// SPDX-License-Identifier: MIT
//
// What the viewer serves over HTTP: the page's own files (compiled in, viewer/page_files.h), a character's
// file by its configured name under /characters/NAME and a stream's source file under /streams/NAME (the
// name is looked up in ViewerOptions' lists, never read as a path), beside a glTF the files its buffers
// and images name (viewer/gltf_references.h) under /characters/NAME/URI (/streams/NAME/URI), and a 404
// for anything else. three.js, under /three/, is a file mount libwebsockets serves itself (viewer.cc).
#pragma once

#include <cstddef>
#include <cstdio>
#include <string>
#include <string_view>
#include <vector>

#include "viewer/page_files.h"
#include "viewer/viewer.h"

struct lws;

namespace animera::viewer {

// The files on disk the viewer may serve, listed once when it starts and only looked up after.
class ServedFiles {
 public:
  ServedFiles() = default;
  // Reads each glTF (.gltf, or a .glb's or .vrm's JSON chunk) of `options`' character and stream files
  // for the files it names beside it; one that cannot be read is still served itself, and a line
  // naming it goes to `log` (when not null).
  static ServedFiles Of(const ViewerOptions& options, FILE* log);
  // The path on disk served under `uri` (as libwebsockets gives it: decoded, "." and ".." resolved),
  // or empty.
  std::string PathOf(std::string_view uri) const;

 private:
  struct Served {
    std::string under;                // "/characters/NAME" or "/streams/NAME"
    std::string path;                 // the file itself
    std::vector<std::string> beside;  // what its glTF names, relative to its directory
  };
  std::vector<Served> files_;
};

// Per HTTP connection (libwebsockets allocates it zeroed): the page file being sent and how far.
struct HttpTransfer {
  const PageFile* file;
  size_t offset;
};

// Answers the request for `uri` (LWS_CALLBACK_HTTP); returns what the callback returns.
int AnswerHttpRequest(lws* wsi, HttpTransfer& transfer, std::string_view uri, const ServedFiles& files);
// Sends the next piece of a page file (LWS_CALLBACK_HTTP_WRITEABLE); returns what the callback returns.
int SendHttpPiece(lws* wsi, HttpTransfer& transfer);

}  // namespace animera::viewer
