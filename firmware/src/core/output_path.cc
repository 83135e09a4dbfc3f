#include "aclm/firmware/core/output_path.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace aclm::firmware {

bool CheckOutputWritable(const char* flag, const std::string& path, std::string* error) {
  if (path.empty()) return true;
  struct stat st {};
  const bool existed = ::stat(path.c_str(), &st) == 0;
  if (existed && S_ISDIR(st.st_mode)) {
    *error = std::string(flag) + " '" + path + "' cannot be written: it is a directory";
    return false;
  }
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0) {
    *error = std::string(flag) + " '" + path + "' cannot be written: " + std::strerror(errno);
    return false;
  }
  ::close(fd);
  if (!existed) ::unlink(path.c_str());
  return true;
}

std::string PartOutputPath(const std::string& path, const std::string& part) {
  const std::size_t slash = path.rfind('/');
  const std::size_t name = slash == std::string::npos ? 0 : slash + 1;
  const std::size_t dot = path.rfind('.');
  // A leading dot (".box") names a hidden file, not an extension.
  if (dot == std::string::npos || dot <= name) return path + "." + part;
  return path.substr(0, dot) + "." + part + path.substr(dot);
}

}  // namespace aclm::firmware
