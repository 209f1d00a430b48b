// SPDX-License-Identifier: MIT
#include "server/background.h"

namespace animera::server {

void BuildQueue::Push(std::unique_ptr<engine::RetargetBuild> build) {
  // Shared by the two halves: std::function needs a copyable capture.
  auto shared = std::make_shared<std::unique_ptr<engine::RetargetBuild>>(std::move(build));
  pool_.Post([shared] { (*shared)->Run(); }, [this, shared] { done_(std::move(*shared)); });
}

bool Reloader::Start() {
  if (running_) return false;
  running_ = true;
  auto result = std::make_shared<Result<ServerConfig>>(MakeError("not loaded"));
  pool_.Post(
      [this, result] {
        *result = LoadServerConfig(path_);
        if (*result && adjust_) {
          if (Status s = adjust_(**result); !s) *result = s.error();
        }
      },
      [this, result] {
        running_ = false;
        done_(*result);
      });
  return true;
}

}  // namespace animera::server
