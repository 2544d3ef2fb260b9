#pragma once
// The HTTP server's workers: one connection holds one worker until it is answered, and cpp-httplib
// has no deadline for a request's headers (only one per read), so a client that sends a byte a
// second, or an open event stream, keeps its worker. A fixed pool of 16 was stopped by 16 such
// sockets. This pool grows a worker for each connection waiting, up to `max` (kept until
// shutdown): a few pages cost a few threads, and starving the API takes `max` sockets held open
// at once.
#include <httplib.h>
#include <condition_variable>
#include <cstddef>
#include <deque>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace tbt::editor {

class GrowingPool : public httplib::TaskQueue {
 public:
  explicit GrowingPool(std::size_t max) : max_(max) {}
  GrowingPool(const GrowingPool&) = delete;
  GrowingPool& operator=(const GrowingPool&) = delete;
  ~GrowingPool() override { shutdown(); }

  void enqueue(std::function<void()> fn) override {
    std::lock_guard<std::mutex> l(mutex_);
    if (stopping_) return;
    tasks_.push_back(std::move(fn));
    // More tasks waiting than idle workers to take them (a woken worker counts as idle until it
    // has the lock): one more worker, within the bound.
    if (tasks_.size() > idle_workers_ && threads_.size() < max_) {
      threads_.emplace_back([this] { work(); });
    } else {
      wake_.notify_one();
    }
  }

  void shutdown() override {
    {
      std::lock_guard<std::mutex> l(mutex_);
      if (stopping_) return;
      stopping_ = true;
    }
    wake_.notify_all();
    for (auto& t : threads_) {
      if (t.joinable()) t.join();
    }
  }

 private:
  void work() {
    std::unique_lock<std::mutex> l(mutex_);
    while (true) {
      ++idle_workers_;
      wake_.wait(l, [this] { return stopping_ || !tasks_.empty(); });
      --idle_workers_;
      if (tasks_.empty()) return;  // stopping, and every task run
      auto fn = std::move(tasks_.front());
      tasks_.pop_front();
      l.unlock();
      fn();
      l.lock();
    }
  }

  const std::size_t max_;
  std::mutex mutex_;
  std::condition_variable wake_;
  std::deque<std::function<void()>> tasks_;
  std::vector<std::thread> threads_;
  std::size_t idle_workers_ = 0;
  bool stopping_ = false;
};

}  // namespace tbt::editor
