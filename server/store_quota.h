// Admission against a store's capacity (api::Limits max_stored_clips,
// max_stored_graphs, max_stored_joint_frames): a request takes a slot (of weight 1
// for a count, the build's estimated joint-frames for the graphs' memory) before it
// spends any work on a new stored object (parsing an upload, registering a build),
// and gives it back once the object is stored (it then counts in the store's own
// total) or refused. The store's total plus the weight held never exceeds the
// capacity, so concurrent requests cannot pass the limit together; deletes free
// room at once.
#pragma once

#include <functional>
#include <mutex>

namespace mg::server {

class StoreQuota {
 public:
  // `stored` reports the store's current total (objects, joint-frames); it is called
  // under the quota's lock and must only grow while a slot is held for the growth.
  StoreQuota(long long capacity, std::function<long long()> stored)
      : capacity_(capacity), stored_(std::move(stored)) {}

  // A held slot; gives its weight back when destroyed.
  class Slot {
   public:
    Slot() = default;
    Slot(StoreQuota* quota, long long weight) : quota_(quota), weight_(weight) {}
    Slot(Slot&& o) noexcept : quota_(o.quota_), weight_(o.weight_) { o.quota_ = nullptr; }
    Slot& operator=(Slot&&) = delete;
    Slot(const Slot&) = delete;
    ~Slot() {
      if (quota_) quota_->Give(weight_);
    }
    explicit operator bool() const { return quota_ != nullptr; }

   private:
    StoreQuota* quota_ = nullptr;
    long long weight_ = 0;
  };

  // A held slot of `weight`, or an empty one when the store's total plus the weight
  // held plus `weight` would pass the capacity.
  Slot TryTake(long long weight = 1);
  long long capacity() const { return capacity_; }
  long long stored() const { return stored_(); }  // for messages

 private:
  void Give(long long weight);

  const long long capacity_;
  const std::function<long long()> stored_;
  std::mutex mu_;
  long long held_ = 0;  // guarded by mu_
};

}  // namespace mg::server
