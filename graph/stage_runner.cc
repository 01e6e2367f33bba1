#include "graph/stage_runner.h"

#include <utility>

namespace mg::graph {

Result<PreparedDatabase> RunDatabaseStages(ClipSet clips, const BuildParams& params, StageRunner& stages) {
  BuildReport* rep = stages.report();
  auto pieces = stages.Run(BuildStage::kClean, [&](const StageContext& ctx) {
    return CleanStage(std::move(clips), params, rep, ctx);
  });
  if (!pieces.ok()) return pieces.error();
  auto resampled = stages.Run(BuildStage::kResample, [&](const StageContext& ctx) {
    return ResampleStage(std::move(pieces).value(), params, rep, ctx);
  });
  if (!resampled.ok()) return resampled.error();
  auto db = stages.Run(BuildStage::kDatabase, [&](const StageContext& ctx) {
    return DatabaseStage(std::move(resampled).value(), params, rep, ctx);
  });
  if (!db.ok()) return db.error();
  PreparedDatabase out;
  out.db = std::move(db).value();
  auto contacts = stages.Run(BuildStage::kContacts, [&](const StageContext& ctx) {
    return ContactsStage(*out.db, params, rep, ctx);
  });
  if (!contacts.ok()) return contacts.error();
  out.contacts = std::move(contacts).value();
  return out;
}

}  // namespace mg::graph
