#include "dfslam/util/file.h"

#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "dfslam/util/error.h"

namespace dfslam {
namespace fs = std::filesystem;

void RequireFile(const std::string& path, const std::string& what) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw FileError(DescribeProblem(path, "", what + " does not exist"));
  if (!fs::is_regular_file(path, ec)) {
    throw FileError(DescribeProblem(path, "", what + " is not a regular file"));
  }
}

void RequireDirectory(const std::string& path, const std::string& what) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw FileError(DescribeProblem(path, "", what + " does not exist"));
  if (!fs::is_directory(path, ec)) {
    throw FileError(DescribeProblem(path, "", what + " is not a directory"));
  }
}

std::string ReadFileToString(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw FileError(DescribeProblem(path, "", std::string("cannot open: ") + std::strerror(errno)));
  std::ostringstream buffer;
  buffer << in.rdbuf();
  if (in.bad()) throw FileError(DescribeProblem(path, "", "read error"));
  return buffer.str();
}

void WriteFileAtomically(const std::string& requested_path, const std::string& contents) {
  // The rename below replaces whatever `path` names: a link is followed to its file, and
  // anything but a regular file (a device such as /dev/null, a FIFO, a folder) is refused rather
  // than replaced by a plain file.
  std::error_code status_ec;
  std::string path = requested_path;
  if (fs::is_symlink(fs::symlink_status(path, status_ec))) {
    path = fs::weakly_canonical(path, status_ec).string();
    if (status_ec) path = requested_path;
  }
  const fs::file_status status = fs::status(path, status_ec);
  if (fs::exists(status) && !fs::is_regular_file(status)) {
    throw FileError(DescribeProblem(requested_path, "",
                                    "exists and is not a regular file (a folder, device or "
                                    "FIFO); it is not replaced"));
  }
  const std::string tmp = path + ".tmp." + std::to_string(::getpid());
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) {
      throw FileError(DescribeProblem(tmp, "", std::string("cannot create: ") + std::strerror(errno)));
    }
    out.write(contents.data(), static_cast<std::streamsize>(contents.size()));
    out.flush();
    if (!out) {
      std::error_code ec;
      fs::remove(tmp, ec);
      throw FileError(DescribeProblem(tmp, "", "write failed (disk full?)"));
    }
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw FileError(DescribeProblem(path, "", "cannot rename temporary file into place"));
  }
}

void MakeDirectories(const std::string& path) {
  std::error_code ec;
  fs::create_directories(path, ec);
  if (ec || !fs::is_directory(path)) {
    throw FileError(DescribeProblem(path, "", "cannot create directory: " + ec.message()));
  }
}

void PrepareOutputFolder(const std::string& path, bool allow_non_empty, const std::string& hint) {
  std::error_code ec;
  const fs::file_status status = fs::status(path, ec);
  if (ec && status.type() != fs::file_type::not_found) {
    throw FileError(DescribeProblem(path, "", "cannot inspect the output path: " + ec.message()));
  }
  if (status.type() == fs::file_type::not_found) {
    MakeDirectories(path);
  } else if (status.type() != fs::file_type::directory) {
    throw FileError(DescribeProblem(path, "", "output path exists and is not a folder"));
  } else {
    const bool empty = fs::is_empty(path, ec);
    if (ec) {
      throw FileError(DescribeProblem(path, "", "cannot list the output folder: " + ec.message()));
    }
    if (!empty && !allow_non_empty) {
      throw FileError(DescribeProblem(
          path, "",
          "output folder exists and is not empty; refusing to write into it (" + hint + ")"));
    }
  }
  // A name no user file has (pid), and never one that exists: the probe must not replace anything.
  const std::string probe = JoinPath(path, ".dfslam_write_probe." + std::to_string(::getpid()));
  if (fs::exists(probe, ec)) return;
  if (!std::ofstream(probe)) {
    throw FileError(DescribeProblem(path, "", "output folder is not writable"));
  }
  fs::remove(probe, ec);
}

std::string JoinPath(const std::string& a, const std::string& b) {
  return (fs::path(a) / fs::path(b)).string();
}

bool SameFile(const std::string& a, const std::string& b) {
  if (a == b) return true;
  struct stat sa {}, sb {};
  if (::stat(a.c_str(), &sa) == 0 && ::stat(b.c_str(), &sb) == 0) {
    return sa.st_dev == sb.st_dev && sa.st_ino == sb.st_ino;
  }
  std::error_code ec_a, ec_b;
  const fs::path pa = fs::weakly_canonical(fs::absolute(a, ec_a), ec_a);
  const fs::path pb = fs::weakly_canonical(fs::absolute(b, ec_b), ec_b);
  return !ec_a && !ec_b && pa == pb;
}

}  // namespace dfslam
