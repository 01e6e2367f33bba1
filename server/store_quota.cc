#include "server/store_quota.h"

namespace mg::server {

StoreQuota::Slot StoreQuota::TryTake(long long weight) {
  std::lock_guard<std::mutex> lock(mu_);
  // The stored total only grows while its adder holds a slot (the object is added
  // before the slot is given back), so total + held bounds it from above.
  if (weight < 0 || stored_() + held_ + weight > capacity_) return Slot();
  held_ += weight;
  return Slot(this, weight);
}

void StoreQuota::Give(long long weight) {
  std::lock_guard<std::mutex> lock(mu_);
  held_ -= weight;
}

}  // namespace mg::server
