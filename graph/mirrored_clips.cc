#include "graph/mirrored_clips.h"

#include <Eigen/Core>
#include <set>
#include <string>

#include "core/mirror.h"

namespace mg::graph {

void AddMirroredClips(MotionDatabase* db, BuildReport* report) {
  BuildReport local;
  BuildReport* rep = report ? report : &local;
  // Canonical clips are +Y up (core/source_layout.h).
  auto map = core::FindMirror(*db->skeleton, Eigen::Vector3d::UnitY());
  if (!map.ok()) {
    rep->notes.push_back(map.error().message + "; no mirrored clips added");
    return;
  }
  std::set<std::string> names;
  for (const ClipSource& s : db->sources) names.insert(s.name);
  const size_t n0 = db->clips.size();
  db->clips.reserve(2 * n0);
  db->sources.reserve(2 * n0);
  int added = 0;
  for (size_t c = 0; c < n0; ++c) {
    auto mirrored = core::MirrorMotion(db->clips[c], *map, "");
    if (!mirrored.ok()) {  // checked per skeleton above; cannot differ per clip
      rep->notes.push_back(db->sources[c].name + ": " + mirrored.error().message + "; not mirrored");
      continue;
    }
    ClipSource s = db->sources[c];
    std::string name = s.name + "_mirror";
    for (int k = 2; names.count(name); ++k) name = s.name + "_mirror" + std::to_string(k);
    names.insert(name);
    s.name = name;
    mirrored->set_name(name);
    db->clips.push_back(std::move(mirrored).value());
    db->sources.push_back(std::move(s));
    ++added;
  }
  rep->mirrored_clips = added;
  rep->notes.push_back("mirror: " + std::to_string(added) + " mirrored pieces added (" +
                       std::to_string(map->pairs) + " joint pairs, largest bone asymmetry " +
                       std::to_string(map->max_error / db->skeleton->CharacteristicLength()) + " body lengths)");
}

int CountMirrorTransitions(const MotionGraph& graph, int mirrored_clips) {
  if (mirrored_clips <= 0) return 0;
  const int first = graph.database().num_clips() - mirrored_clips;
  int n = 0;
  for (const Transition& t : graph.transitions()) n += t.from_clip >= first || t.to_clip >= first;
  return n;
}

}  // namespace mg::graph
