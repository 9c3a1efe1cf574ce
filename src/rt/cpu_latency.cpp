#include "robocut/rt/cpu_latency.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace robocut::rt {

CpuLatencyHold::CpuLatencyHold(std::int32_t us, const std::string& path) : us_(us) {
  fd_ = ::open(path.c_str(), O_WRONLY | O_CLOEXEC);
  if (fd_ < 0) {
    error_ = path + ": " + std::strerror(errno);
    return;
  }
  // The interface takes the value as a binary 32-bit integer (or as hex text).
  if (::write(fd_, &us, sizeof us) != static_cast<ssize_t>(sizeof us)) {
    error_ = path + ": writing the latency bound failed: " + std::strerror(errno);
    ::close(fd_);
    fd_ = -1;
  }
}

CpuLatencyHold::~CpuLatencyHold() {
  if (fd_ >= 0) ::close(fd_);  // closing the file releases the request
}

}  // namespace robocut::rt
