// SPDX-License-Identifier: MIT
#include "viewer/http_files.h"

#include <libwebsockets.h>

#include <algorithm>
#include <cstring>

namespace animera::viewer {
namespace {

const char* MimeType(std::string_view name) {
  if (name.ends_with(".html")) return "text/html; charset=utf-8";
  if (name.ends_with(".js")) return "text/javascript; charset=utf-8";
  if (name.ends_with(".css")) return "text/css; charset=utf-8";
  if (name.ends_with(".gltf")) return "model/gltf+json";
  if (name.ends_with(".glb") || name.ends_with(".vrm")) return "model/gltf-binary";
  return "application/octet-stream";
}

int NotFound(lws* wsi) {
  if (lws_return_http_status(wsi, HTTP_STATUS_NOT_FOUND, nullptr)) return -1;
  return lws_http_transaction_completed(wsi) ? -1 : 0;
}

}  // namespace

int AnswerHttpRequest(lws* wsi, HttpTransfer& transfer, std::string_view uri, const ViewerOptions& options) {
  if (uri.empty() || uri == "/") uri = "/index.html";
  // A character file by its configured name (or a stream's source file by the stream's): the name
  // is looked up in the list, never read as a path.
  const bool stream = uri.starts_with("/streams/");
  if (stream || uri.starts_with("/characters/")) {
    transfer.file = nullptr;
    const std::string_view name = uri.substr(stream ? 9 : 12);
    for (const auto& [character, path] : stream ? options.stream_files : options.character_files) {
      if (character != name) continue;
      const int served = lws_serve_http_file(wsi, path.c_str(), MimeType(path), nullptr, 0);
      return served < 0 || (served > 0 && lws_http_transaction_completed(wsi)) ? -1 : 0;
    }
    return NotFound(wsi);
  }
  transfer.file = FindPageFile(uri.substr(1));
  transfer.offset = 0;
  if (transfer.file == nullptr || lws_hdr_total_length(wsi, WSI_TOKEN_GET_URI) <= 0) return NotFound(wsi);
  unsigned char buffer[LWS_PRE + 1024];
  unsigned char *start = buffer + LWS_PRE, *p = start, *end = buffer + sizeof buffer - 1;
  if (lws_add_http_common_headers(wsi, HTTP_STATUS_OK, MimeType(transfer.file->name), transfer.file->contents.size(), &p, end) ||
      lws_add_http_header_by_name(wsi, reinterpret_cast<const unsigned char*>("cache-control:"),
                                  reinterpret_cast<const unsigned char*>("no-store"), 8, &p, end) ||
      lws_add_http_header_by_name(wsi, reinterpret_cast<const unsigned char*>("x-content-type-options:"),
                                  reinterpret_cast<const unsigned char*>("nosniff"), 7, &p, end) ||
      lws_finalize_write_http_header(wsi, start, &p, end)) {
    return 1;
  }
  lws_callback_on_writable(wsi);
  return 0;
}

int SendHttpPiece(lws* wsi, HttpTransfer& transfer) {
  constexpr size_t kChunk = 16 * 1024;
  unsigned char buffer[LWS_PRE + kChunk];
  const std::string_view body = transfer.file->contents;
  const size_t n = std::min(kChunk, body.size() - transfer.offset);
  std::memcpy(buffer + LWS_PRE, body.data() + transfer.offset, n);
  transfer.offset += n;
  const bool last = transfer.offset == body.size();
  if (lws_write(wsi, buffer + LWS_PRE, n, last ? LWS_WRITE_HTTP_FINAL : LWS_WRITE_HTTP) != static_cast<int>(n)) return 1;
  if (!last) {
    lws_callback_on_writable(wsi);
    return 0;
  }
  transfer.file = nullptr;
  return lws_http_transaction_completed(wsi) ? -1 : 0;
}

}  // namespace animera::viewer
