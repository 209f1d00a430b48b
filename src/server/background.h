// SPDX-License-Identifier: MIT
//
// Work the loop hands to its worker pool (server/worker_pool.h) and takes back on the loop thread:
// retarget builds, and configuration reloads (SIGHUP: the file read and checked off the loop, one
// reload at a time).
#pragma once

#include <functional>
#include <memory>
#include <string>

#include "base/result.h"
#include "engine/outputs.h"
#include "server/config.h"
#include "server/worker_pool.h"

namespace animera::server {

class BuildQueue {
 public:
  using Done = std::function<void(std::unique_ptr<engine::RetargetBuild>)>;
  // `done` runs on the loop thread with each finished build (builds cancelled at shutdown are dropped).
  BuildQueue(WorkerPool& pool, Done done) : pool_(pool), done_(std::move(done)) {}
  void Push(std::unique_ptr<engine::RetargetBuild> build);

 private:
  WorkerPool& pool_;
  Done done_;
};

class Reloader {
 public:
  using Done = std::function<void(Result<ServerConfig>&)>;
  // `adjust` runs after each load on the worker thread (what the command line added); a failure of
  // either keeps the running configuration. `done` runs on the loop thread.
  Reloader(WorkerPool& pool, std::string path, std::function<Status(ServerConfig&)> adjust, Done done)
      : pool_(pool), path_(std::move(path)), adjust_(std::move(adjust)), done_(std::move(done)) {}
  // False when a reload is already under way.
  bool Start();

 private:
  WorkerPool& pool_;
  std::string path_;
  std::function<Status(ServerConfig&)> adjust_;
  Done done_;
  bool running_ = false;
};

}  // namespace animera::server
