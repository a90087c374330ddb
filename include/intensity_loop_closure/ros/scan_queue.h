#pragma once
/// @file scan_queue.h
/// @brief The bounded hand-over between the subscriber callback (which must never wait for the
/// detector) and the worker thread that processes scans.

#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <mutex>
#include <utility>

namespace ilc {

/// @brief A bounded FIFO queue: push() never blocks on a busy consumer; when the queue is full
/// the oldest item is dropped (and counted), so the worker always gets the most recent scans.
template <typename T>
class ScanQueue {
 public:
  /// @param capacity items kept at most (at least 1).
  explicit ScanQueue(std::size_t capacity) : capacity_(capacity < 1 ? 1 : capacity) {}

  /// @brief Appends @p item; returns the number of items dropped to make room (0 or 1). Items
  /// pushed after close() are dropped and counted.
  std::size_t push(T item) {
    std::size_t dropped = 0;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (closed_) {
        ++dropped_;
        return 1;
      }
      while (items_.size() >= capacity_) {
        items_.pop_front();
        ++dropped;
      }
      items_.push_back(std::move(item));
      dropped_ += dropped;
    }
    ready_.notify_one();
    return dropped;
  }

  /// @brief Waits for an item and moves it into @p out; returns false once closed and empty.
  bool pop(T& out) {
    std::unique_lock<std::mutex> lock(mutex_);
    ready_.wait(lock, [this] { return closed_ || !items_.empty(); });
    if (items_.empty()) return false;
    out = std::move(items_.front());
    items_.pop_front();
    return true;
  }

  /// @brief Wakes the consumer; later push() calls are dropped. Without @p drain the waiting
  /// items are discarded and every further pop() returns false; with it pop() still returns
  /// them, then false (queue_policy process_all: nothing accepted is lost at shutdown). Returns
  /// the number of items left to the consumer.
  std::size_t close(bool drain = false) {
    std::size_t left = 0;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      closed_ = true;
      if (!drain) items_.clear();
      left = items_.size();
    }
    ready_.notify_all();
    return left;
  }

  std::size_t size() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return items_.size();
  }
  std::size_t capacity() const { return capacity_; }
  /// @brief Items dropped since construction.
  uint64_t dropped() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return dropped_;
  }

 private:
  const std::size_t capacity_;
  mutable std::mutex mutex_;
  std::condition_variable ready_;
  std::deque<T> items_;
  uint64_t dropped_ = 0;
  bool closed_ = false;
};

}  // namespace ilc
