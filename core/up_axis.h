// Which world axis of a BVH file points up. BVH does not say; most files are Y-up,
// exports from Z-up tools (3ds Max, some Blender set-ups) are Z-up. kAuto reads it from
// the animated frames (core/body_analysis.h); kY / kZ state it (+Y / +Z up).
#pragma once

#include <optional>
#include <string_view>

namespace mg::core {

enum class UpAxis : unsigned char { kAuto, kY, kZ };

// "auto", "y", "z".
inline const char* UpAxisName(UpAxis up) {
  switch (up) {
    case UpAxis::kY: return "y";
    case UpAxis::kZ: return "z";
    case UpAxis::kAuto: break;
  }
  return "auto";
}

// Inverse of UpAxisName (also accepts "Y", "Z", "AUTO"); nullopt when unknown.
inline std::optional<UpAxis> ParseUpAxis(std::string_view s) {
  if (s == "auto" || s == "AUTO") return UpAxis::kAuto;
  if (s == "y" || s == "Y") return UpAxis::kY;
  if (s == "z" || s == "Z") return UpAxis::kZ;
  return std::nullopt;
}

}  // namespace mg::core
