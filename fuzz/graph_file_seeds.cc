// Writes seed graph files for graph_file_fuzz into a directory (fuzz/run_graph_fuzz.sh
// runs it before fuzzing; the seeds are not committed, they are rebuilt each time):
//   generated.graph  a real build (BuildGraph) of a shortened built-in locomotion set
//                    (core::GenerateLocomotionSet at 8 fps, 2 s clips): 21 joints
//   tiny.graph       a hand-made 3-joint graph with short clips, so most mutations land
//                    in headers, skeleton, transitions and records rather than frames
// Usage: graph_file_seeds OUT_DIR
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "core/file_io.h"
#include "core/locomotion_generator.h"
#include "graph/graph_builder.h"
#include "graph/graph_file.h"

namespace {

using mg::core::Channel;

int Fail(const std::string& what) {
  std::fprintf(stderr, "graph_file_seeds: %s\n", what.c_str());
  return 1;
}

mg::Result<std::string> GeneratedSeed() {
  mg::core::LocomotionOptions options;
  options.fps = 8;
  options.clip_seconds = 2;
  options.turn_rates_deg_s = {60};
  options.include_start_stop = false;
  std::vector<mg::core::Motion> clips = mg::core::GenerateLocomotionSet(options);
  mg::graph::BuildParams params;
  params.fps = 8;
  params.window_s = 0.25;
  params.contacts = false;
  params.image_size = 16;
  auto built = mg::graph::BuildGraph(std::move(clips), {}, params);
  if (!built.ok()) return built.error();
  return mg::graph::SerializeGraph(*built->graph, params, built->report);
}

mg::Result<std::string> TinySeed() {
  std::vector<mg::core::Joint> joints(3);
  joints[0].name = "Hips";
  joints[0].channels = {Channel::kXposition, Channel::kYposition, Channel::kZposition,
                        Channel::kZrotation, Channel::kXrotation, Channel::kYrotation};
  joints[1].name = "LeftLeg";
  joints[1].parent = 0;
  joints[1].offset = {4, -2, 0};
  joints[1].channels = {Channel::kZrotation, Channel::kXrotation, Channel::kYrotation};
  joints[1].end_site = Eigen::Vector3d(0, -16, 1);
  joints[2].name = "RightLeg";
  joints[2].parent = 0;
  joints[2].offset = {-4, -2, 0};
  joints[2].channels = {Channel::kZrotation, Channel::kXrotation, Channel::kYrotation};
  joints[2].end_site = Eigen::Vector3d(0, -16, 1);
  auto skeleton = mg::core::Skeleton::Create(std::move(joints));
  if (!skeleton.ok()) return skeleton.error();
  auto sk = std::make_shared<const mg::core::Skeleton>(std::move(skeleton).value());

  auto db = std::make_shared<mg::graph::MotionDatabase>();
  db->skeleton = sk;
  for (int c = 0; c < 2; ++c) {
    const int frames = 8;
    mg::core::Motion m(sk, 1.0 / 30, frames);
    m.set_name("clip" + std::to_string(c));
    for (int f = 0; f < frames; ++f) {
      const double a = 0.5 * std::sin(0.8 * f + c);
      m.translation(f, 0) = Eigen::Vector3d(0.1 * c, 18, 2.0 * f);
      m.rotation(f, 0) = Eigen::Quaterniond(Eigen::AngleAxisd(0.05 * f, Eigen::Vector3d::UnitY()));
      m.rotation(f, 1) = Eigen::Quaterniond(Eigen::AngleAxisd(a, Eigen::Vector3d::UnitX()));
      m.rotation(f, 2) = Eigen::Quaterniond(Eigen::AngleAxisd(-a, Eigen::Vector3d::UnitX()));
    }
    db->clips.push_back(std::move(m));
    db->sources.push_back({"clip" + std::to_string(c), "clip" + std::to_string(c) + ".bvh", 0x1234u + c, 0, 30});
  }
  MG_RETURN_IF_ERROR(db->Finalize());
  auto transition = [](int from_clip, int from_frame, int to_clip, int to_frame) {
    mg::graph::Transition t;
    t.from_clip = from_clip;
    t.from_frame = from_frame;
    t.to_clip = to_clip;
    t.to_frame = to_frame;
    t.cost = 0.01f;
    t.align = {0.25, 1.5, -2};
    return t;
  };
  mg::graph::GraphAssemblyOptions assembly;
  assembly.window_frames = 2;
  auto graph = mg::graph::MotionGraph::Build(db, {transition(0, 5, 1, 2), transition(1, 5, 0, 2)}, assembly);
  if (!graph.ok()) return graph.error();
  mg::graph::BuildParams params;
  params.window_s = 2.0 / 30;
  params.threshold = 0.05;
  mg::graph::BuildReport report;
  report.clips_in = 2;
  report.transitions = 2;
  report.notes = {"tiny fuzz seed"};
  report.stages = {{"transitions", 0.001}};
  return mg::graph::SerializeGraph(**graph, params, report);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) return Fail("usage: graph_file_seeds OUT_DIR");
  const std::filesystem::path dir = argv[1];
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return Fail("cannot create " + dir.string() + ": " + ec.message());
  const std::pair<const char*, mg::Result<std::string> (*)()> seeds[] = {{"generated.graph", GeneratedSeed},
                                                                         {"tiny.graph", TinySeed}};
  for (const auto& [name, make] : seeds) {
    auto bytes = make();
    if (!bytes.ok()) return Fail(std::string(name) + ": " + bytes.error().message);
    // The seed must be a valid file, or the fuzzer starts from nothing.
    if (auto parsed = mg::graph::ParseGraph(*bytes, name); !parsed.ok())
      return Fail(std::string(name) + " does not parse: " + parsed.error().message);
    if (mg::Status s = mg::core::WriteFileAtomic(dir / name, *bytes); !s.ok()) return Fail(s.error().message);
    std::printf("%s: %zu bytes\n", (dir / name).string().c_str(), bytes->size());
  }
  return 0;
}
