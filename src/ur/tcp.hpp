// A blocking TCP connection to a controller port (dashboard, primary). Private to ur/.
#pragma once

#include <string>

namespace robocut::ur::detail {

/// Connected socket to host:port; throws IoError naming `what` and the endpoint.
int open_tcp(const std::string& host, int port, const char* what);

}  // namespace robocut::ur::detail
