// Graphs known to the server, in memory and on disk under <dir>:
//   <id>.json   api::GraphInfo (status building / ready / failed), written before a
//               build starts and rewritten when it ends
//   <id>.graph  graph file (graph/graph_file.h: versioned, checksummed), ready graphs
//   <id>.png    the distance picture of the build (optional)
// All writes are atomic (core::WriteFileAtomic). File names are built only from
// ids that pass api::IsValidId: no request string ever reaches the file system.
//
// On Open: a graph recorded as "building" was interrupted by the previous process
// and is reported failed ("interrupted by restart"); a ready graph whose file does
// not load (bad checksum, truncated, wrong version) is refused with a log line and
// reported failed with the loader's message, never served; a file of another format
// version is flagged (GraphEntry::older_format; Service rebuilds it from its clips
// when they are stored, else its message says how to rebuild it). Temp files of
// interrupted writes and .graph / .png files no metadata refers to are removed.
//
// Thread safety: the registry map is guarded by a shared_mutex; each entry's
// mutable state by the entry's own mutex. Lock order: map, then entry - never an
// entry lock while waiting for the map. File writes happen outside both locks, but
// for the metadata a build's end writes (Complete) and Fail's: under the entry's lock,
// so that a concurrent Remove either precedes them or removes what they wrote.
// Served graphs are serving bundles (graph/serving_graph.h: the graph, its search
// tables, motion matching's tables), made once when the graph is loaded (Open) or
// built (Complete), before any request sees it; immutable, shared by request threads.
// No request builds a table.
#pragma once

#include <atomic>
#include <filesystem>
#include <initializer_list>
#include <map>
#include <memory>
#include <mutex>
#include <shared_mutex>
#include <string>
#include <string_view>
#include <vector>

#include "api/graph_info.h"
#include "core/result.h"
#include "graph/graph_builder.h"
#include "graph/motion_graph.h"
#include "graph/serving_graph.h"
#include "server/log.h"

namespace mg::server {

struct GraphEntry {
  std::string id, name;                      // fixed at registration (read without the lock)
  mutable std::mutex mu;
  api::GraphInfo info;                       // guarded by mu
  graph::ServingGraphPtr serving;            // guarded by mu; set once when ready (its tables built)
  std::shared_ptr<const std::string> png;    // guarded by mu; distance picture PNG bytes, may be null
  bool deleted = false;                      // guarded by mu; set by Remove, the build then discards its result
  std::atomic<bool> cancel{false};           // polled by the build
  bool older_format = false;                 // guarded by mu; failed at Open: a graph file of another format version
  long long build_joint_frames = 0;          // guarded by mu; while building: the build's estimate (frames x joints)
};

// A consistent copy of an entry's state.
struct GraphSnapshot {
  api::GraphInfo info;
  graph::ServingGraphPtr serving;  // null unless ready
  std::shared_ptr<const std::string> png;
};

class GraphRegistry {
 public:
  static Result<std::unique_ptr<GraphRegistry>> Open(const std::filesystem::path& dir, LogSink log);

  // Registers a graph about to be built: status building, stage "queued", metadata
  // written. info.id must be empty (a new id is generated). kFailedPrecondition when
  // another graph has the same name. joint_frames: the build's estimated size
  // (StoredJointFrames counts it while the graph builds).
  Result<std::shared_ptr<GraphEntry>> Create(api::GraphInfo info, long long joint_frames = 0);

  // By id, then by name; nullptr when unknown.
  std::shared_ptr<GraphEntry> Find(std::string_view id_or_name) const;
  static GraphSnapshot Snapshot(const GraphEntry& entry);
  std::vector<GraphSnapshot> List() const;  // by creation time, then id

  // Forgets the graph, cancels its build if running, deletes its files. kNotFound.
  Result<GraphSnapshot> Remove(std::string_view id_or_name);
  // Forgets a graph that is not building and keeps its files (served again after
  // a restart that loads it): `serve --no-default` hides a stored `default` this
  // way. kNotFound; kFailedPrecondition while it builds.
  Result<GraphSnapshot> Unload(std::string_view id);

  // A failed entry (a graph file of an older format version) back to building /
  // queued, metadata rewritten; the caller then runs its build.
  Status Requeue(GraphEntry& entry);
  // Build bookkeeping (no effect on a deleted entry). progress in [0, 1].
  void SetProgress(GraphEntry& entry, std::string_view stage, double progress);
  // Makes the graph's serving bundle (its tables), saves graph file (with the
  // bundle's matching features), picture and metadata, then serves it. A failing save
  // marks the graph failed and returns the error; a graph deleted before or while it
  // saves: kCancelled, nothing of it left on disk.
  Status Complete(GraphEntry& entry, graph::BuildOutput output, std::string png);
  void Fail(GraphEntry& entry, std::string message);

  struct Counts {
    int building = 0, ready = 0, failed = 0;
  };
  Counts counts() const;
  size_t size() const;  // graphs registered, any status
  // Frames x joints of the graphs held: a ready graph's own, a building one's
  // estimate, 0 for a failed one (api::Limits::max_stored_joint_frames).
  long long StoredJointFrames() const;

 private:
  GraphRegistry(std::filesystem::path dir, LogSink log) : dir_(std::move(dir)), log_(std::move(log)) {}
  std::filesystem::path PathFor(const std::string& id, const char* ext) const { return dir_ / (id + ext); }
  Status WriteInfo(const api::GraphInfo& info) const;
  // Removes graphs/<id><ext> for each ext (a missing file is fine); a failure is logged.
  void RemoveFiles(const std::string& id, std::initializer_list<const char*> exts) const;

  std::filesystem::path dir_;
  LogSink log_;
  mutable std::shared_mutex mu_;
  std::map<std::string, std::shared_ptr<GraphEntry>> graphs_;  // by id
};

}  // namespace mg::server
