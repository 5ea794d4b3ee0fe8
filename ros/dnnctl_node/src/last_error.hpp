// The C library's message of this thread's last failure, as a std::string (both nodes').
#pragma once

#include <string>

#include "dnnctl.h"

namespace dnnctl_node {

inline std::string last_error() {
  size_t n = dnnctl_last_error(nullptr, 0);
  std::string s(n + 1, '\0');
  dnnctl_last_error(&s[0], s.size());
  s.resize(n);
  return s;
}

}  // namespace dnnctl_node
