// SPDX-License-Identifier: MIT
#include "server/background.h"

namespace animera::server {
namespace {

struct BuildRequest {
  uv_work_t work{};
  BuildQueue::Done* done = nullptr;
  std::unique_ptr<engine::RetargetBuild> build;
};

struct ReloadRequest {
  uv_work_t work{};
  std::string path;
  std::function<Status(ServerConfig&)> adjust;
  std::function<void(Result<ServerConfig>&)> done;
  Result<ServerConfig> result = MakeError("not loaded");
};

}  // namespace

void BuildQueue::Push(std::unique_ptr<engine::RetargetBuild> build) {
  auto* r = new BuildRequest;
  r->done = &done_;
  r->build = std::move(build);
  r->work.data = r;
  uv_queue_work(
      uv_, &r->work, [](uv_work_t* w) { static_cast<BuildRequest*>(w->data)->build->Run(); },
      [](uv_work_t* w, int status) {
        std::unique_ptr<BuildRequest> req(static_cast<BuildRequest*>(w->data));
        if (status == UV_ECANCELED) return;
        (*req->done)(std::move(req->build));
      });
}

bool Reloader::Start() {
  if (running_) return false;
  running_ = true;
  auto* r = new ReloadRequest;
  r->path = path_;
  r->adjust = adjust_;
  r->done = [this](Result<ServerConfig>& result) {
    running_ = false;
    done_(result);
  };
  r->work.data = r;
  uv_queue_work(
      uv_, &r->work,
      [](uv_work_t* w) {
        auto* req = static_cast<ReloadRequest*>(w->data);
        req->result = LoadServerConfig(req->path);
        if (req->result && req->adjust) {
          if (Status s = req->adjust(*req->result); !s) req->result = s.error();
        }
      },
      [](uv_work_t* w, int) {
        std::unique_ptr<ReloadRequest> req(static_cast<ReloadRequest*>(w->data));
        req->done(req->result);
      });
  return true;
}

}  // namespace animera::server
