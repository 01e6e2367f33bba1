#include "server/id_generator.h"

#include <mutex>
#include <random>

#include "api/names.h"

namespace mg::server {

std::string NewId() {
  static std::mutex mu;
  static std::mt19937_64 rng = [] {
    std::random_device rd;
    std::seed_seq seq{rd(), rd(), rd(), rd(), rd(), rd(), rd(), rd()};
    return std::mt19937_64(seq);
  }();
  static constexpr char kAlphabet[] = "abcdefghijklmnopqrstuvwxyz0123456789";
  std::lock_guard<std::mutex> lock(mu);
  std::string id(api::kIdLength, 'a');
  for (char& c : id) c = kAlphabet[rng() % 36];
  return id;
}

}  // namespace mg::server
