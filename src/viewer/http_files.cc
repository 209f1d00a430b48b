// SPDX-License-Identifier: MIT
#include "viewer/http_files.h"

#include <libwebsockets.h>

#include <algorithm>
#include <cstring>

#include "base/text_reader.h"
#include "io/glb.h"
#include "viewer/gltf_references.h"

namespace animera::viewer {
namespace {

const char* MimeType(std::string_view name) {
  if (name.ends_with(".html")) return "text/html; charset=utf-8";
  if (name.ends_with(".js")) return "text/javascript; charset=utf-8";
  if (name.ends_with(".css")) return "text/css; charset=utf-8";
  if (name.ends_with(".gltf")) return "model/gltf+json";
  if (name.ends_with(".glb") || name.ends_with(".vrm")) return "model/gltf-binary";
  if (name.ends_with(".png")) return "image/png";
  if (name.ends_with(".jpg") || name.ends_with(".jpeg")) return "image/jpeg";
  return "application/octet-stream";
}

// The files a served glTF names beside it: from a .gltf's JSON, or a .glb's or .vrm's JSON chunk.
Result<std::vector<std::string>> FilesNamedBy(const std::string& path) {
  const Result<std::string> bytes = ReadFile(path);
  if (!bytes) return bytes.error();
  std::string_view json = *bytes;
  if (!path.ends_with(".gltf")) {
    const Result<GlbChunks> chunks = ReadGlb(*bytes, path);
    if (!chunks) return chunks.error();
    json = chunks->json;
  }
  Result<std::vector<std::string>> beside = GltfFileReferences(json);
  if (!beside) return MakeError(path + ": " + beside.message());
  return beside;
}

int NotFound(lws* wsi) {
  if (lws_return_http_status(wsi, HTTP_STATUS_NOT_FOUND, nullptr)) return -1;
  return lws_http_transaction_completed(wsi) ? -1 : 0;
}

}  // namespace

ServedFiles ServedFiles::Of(const ViewerOptions& options, FILE* log) {
  ServedFiles served;
  for (const auto& [list, under] : {std::pair{&options.character_files, "/characters/"}, std::pair{&options.stream_files, "/streams/"}}) {
    for (const auto& [name, path] : *list) {
      Served& file = served.files_.emplace_back(Served{under + name, path, {}});
      if (!path.ends_with(".gltf") && !path.ends_with(".glb") && !path.ends_with(".vrm")) continue;
      if (Result<std::vector<std::string>> beside = FilesNamedBy(path); beside) {
        file.beside = std::move(*beside);
      } else if (log != nullptr) {
        std::fprintf(log, "animera viewer: %s; it is served, but not the files it names\n", beside.message().c_str());
      }
    }
  }
  return served;
}

std::string ServedFiles::PathOf(std::string_view uri) const {
  for (const Served& file : files_) {
    if (uri == file.under) return file.path;
  }
  for (const Served& file : files_) {
    if (!uri.starts_with(file.under + "/")) continue;
    const std::string_view rest = uri.substr(file.under.size() + 1);
    if (std::find(file.beside.begin(), file.beside.end(), rest) == file.beside.end()) continue;
    const size_t slash = file.path.rfind('/');
    return (slash == std::string::npos ? std::string() : file.path.substr(0, slash + 1)) + std::string(rest);
  }
  return {};
}

int AnswerHttpRequest(lws* wsi, HttpTransfer& transfer, std::string_view uri, const ServedFiles& files) {
  if (uri.empty() || uri == "/") uri = "/index.html";
  // A file on disk only as the list names it: the URI is looked up, never read as a path.
  if (uri.starts_with("/streams/") || uri.starts_with("/characters/")) {
    transfer.file = nullptr;
    const std::string path = files.PathOf(uri);
    if (path.empty()) return NotFound(wsi);
    const int served = lws_serve_http_file(wsi, path.c_str(), MimeType(path), nullptr, 0);
    return served < 0 || (served > 0 && lws_http_transaction_completed(wsi)) ? -1 : 0;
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
