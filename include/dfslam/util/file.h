// Small filesystem helpers that throw FileError with the path in the message.
#ifndef DFSLAM_UTIL_FILE_H_
#define DFSLAM_UTIL_FILE_H_

#include <string>
#include <vector>

namespace dfslam {

// Throws FileError unless `path` is an existing regular file. `what` says what the file is for
// (e.g. "settings file"), and appears in the message.
void RequireFile(const std::string& path, const std::string& what);
// Throws FileError unless `path` is an existing directory.
void RequireDirectory(const std::string& path, const std::string& what);
// Reads the whole file; throws FileError if it cannot.
std::string ReadFileToString(const std::string& path);
// Writes atomically: to "<path>.tmp.<pid>" then rename(2); a link is followed to its file.
// Throws FileError on failure, and when path exists but is not a regular file (folder, device
// such as /dev/null, FIFO): rename would replace it with a plain file.
void WriteFileAtomically(const std::string& path, const std::string& contents);
// True when `a` and `b` name the same file: the same existing file (same device and inode, so
// links count) or, for files not yet there, the same normalised absolute path ("o.txt",
// "./o.txt"). Tools use it to refuse an output that would replace one of their inputs.
bool SameFile(const std::string& a, const std::string& b);
// Creates the directory and its parents if needed; throws FileError on failure.
void MakeDirectories(const std::string& path);
// Makes `path` a folder for a fresh set of outputs: creates it (and its parents) when absent.
// Throws FileError when it exists and is not a folder, cannot be inspected or listed, holds
// anything (unless `allow_non_empty`; the message ends with `hint`, e.g. which option allows
// it), or is not writable (checked with a probe file that is removed again).
void PrepareOutputFolder(const std::string& path, bool allow_non_empty, const std::string& hint);
// "a/b" + "c" -> "a/b/c".
std::string JoinPath(const std::string& a, const std::string& b);

}  // namespace dfslam

#endif  // DFSLAM_UTIL_FILE_H_
