// The fuzz targets' invariant check: a violated invariant is a bug, so it aborts, and libFuzzer
// saves the input that broke it (a plain return would hide it among the rejected inputs).
#pragma once

#include <cstdio>
#include <cstdlib>
#include <string>

// Aborts with the condition's text and a message when `condition` is false.
#define P2A_FUZZ_CHECK(condition, message)                                                       \
  do {                                                                                           \
    if (!(condition)) {                                                                          \
      std::fprintf(stderr, "%s:%d: invariant %s violated: %s\n", __FILE__, __LINE__, #condition, \
                   std::string(message).c_str());                                                \
      std::abort();                                                                              \
    }                                                                                            \
  } while (false)
