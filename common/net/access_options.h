// What a server or client needs for access control, as plain settings (no gRPC types), so that
// options structs can hold them without pulling gRPC into their headers.
#pragma once

#include <string>

namespace p2a::net {

// Server TLS from a PEM certificate chain and private key; both empty: plaintext.
struct ServerTls {
  std::string cert_file;
  std::string key_file;
};

// Client side: TLS that trusts the PEM roots in root_cert_file (empty: plaintext), the name the
// server's certificate must carry where it is not the target's host, and the token sent with
// every call (empty: none).
struct ClientAccess {
  std::string root_cert_file;
  std::string tls_server_name;
  std::string token;
};

class TokenTable;  // access.h

}  // namespace p2a::net
