// dmpkit C++ runner: read dmpkit's model files and step their movements in real time.
//
// Header-only, C++17, no dependencies beyond the standard library. Include this header and
// see docs/cpp.md for the API, the real-time properties and what is supported.
#pragma once

#include "cartesian.hpp"
#include "discrete.hpp"
#include "json.hpp"
#include "linear.hpp"
#include "model.hpp"
#include "rhythmic.hpp"

namespace dmpkit {
constexpr const char* kRunnerVersion = "0.1.0";
}  // namespace dmpkit
