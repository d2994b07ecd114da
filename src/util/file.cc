#include "dfslam/util/file.h"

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

void WriteFileAtomically(const std::string& path, const std::string& contents) {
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

std::string JoinPath(const std::string& a, const std::string& b) {
  return (fs::path(a) / fs::path(b)).string();
}

}  // namespace dfslam
