// SPDX-License-Identifier: MIT
//
// What the viewer serves over HTTP: the page's own files (compiled in, viewer/page_files.h), a character's
// file by its configured name under /characters/NAME and a stream's source file under /streams/NAME (the
// name is looked up in ViewerOptions' lists, never read as a path), and a 404 for anything else. three.js,
// under /three/, is a file mount libwebsockets serves itself (viewer.cc).
#pragma once

#include <cstddef>
#include <string_view>

#include "viewer/page_files.h"
#include "viewer/viewer.h"

struct lws;

namespace animera::viewer {

// Per HTTP connection (libwebsockets allocates it zeroed): the page file being sent and how far.
struct HttpTransfer {
  const PageFile* file;
  size_t offset;
};

// Answers the request for `uri` (LWS_CALLBACK_HTTP); returns what the callback returns.
int AnswerHttpRequest(lws* wsi, HttpTransfer& transfer, std::string_view uri, const ViewerOptions& options);
// Sends the next piece of a page file (LWS_CALLBACK_HTTP_WRITEABLE); returns what the callback returns.
int SendHttpPiece(lws* wsi, HttpTransfer& transfer);

}  // namespace animera::viewer
