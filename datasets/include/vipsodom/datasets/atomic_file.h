// Crash-safe file writing (datasets, trajectories, the results tree): the content goes to a
// temporary file in the target's own directory, is flushed to disk (fsync), and only then renamed
// over the target (rename(2) is atomic within one file system); the directory is fsynced too so the
// rename itself survives a power cut. A reader therefore sees either the old file or the complete
// new one, never a half-written file — which is what lets a resumable sweep trust "metrics.json
// exists" as "this run completed".
#pragma once

#include <filesystem>
#include <functional>
#include <iosfwd>
#include <string>

namespace vipsodom::datasets {

// Writes `content` to `path` atomically. The parent directory must exist. On any failure the
// temporary file is removed, an existing `path` is left untouched, and std::runtime_error is
// thrown naming the file and the OS error.
void writeFileAtomically(const std::filesystem::path& path, const std::string& content);

// As above, with the content produced by `produce`. If `produce` throws, nothing is written
// (no target, no temporary) and the exception propagates unchanged.
void writeFileAtomically(const std::filesystem::path& path,
                         const std::function<void(std::ostream&)>& produce);

// Prefix of the temporary files (".<name>.tmp."): a scanner can recognise files an interrupted
// writer left behind.
bool isAtomicWriteTemporary(const std::filesystem::path& path);

}  // namespace vipsodom::datasets
