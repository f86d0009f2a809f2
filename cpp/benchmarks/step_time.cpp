// Time per step of the C++ runner: dmpkit_step_time MODEL.json DT N_STEPS
// Prints the minimum over 7 runs of N_STEPS steps (a fresh runner each) of the process CPU time
// (std::clock: on a shared machine the wall clock also counts the other processes' turns), in
// ns per step.
#include <algorithm>
#include <ctime>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "dmpkit/dmpkit.hpp"

template <class Make, class Step>
double best_ns(Make make, Step step, int n) {
  std::vector<double> runs;
  volatile double sink = 0.0;
  for (int r = 0; r < 7; ++r) {
    auto runner = make();
    std::clock_t t0 = std::clock();
    for (int k = 0; k < n; ++k) sink = sink + step(runner);
    std::clock_t t1 = std::clock();
    runs.push_back(1e9 * static_cast<double>(t1 - t0) / CLOCKS_PER_SEC / n);
  }
  return *std::min_element(runs.begin(), runs.end());
}

int main(int argc, char** argv) {
  if (argc != 4) {
    std::fprintf(stderr, "usage: %s MODEL.json DT N_STEPS\n", argv[0]);
    return 2;
  }
  const double dt = std::strtod(argv[2], nullptr);
  const int n = std::atoi(argv[3]);
  dmpkit::ModelFile f = dmpkit::load_model(argv[1]);
  double ns = 0.0;
  if (f.model_type == "DiscreteDMP") {
    ns = best_ns([&] { return dmpkit::DiscreteRunner(f.discrete); },
                   [&](dmpkit::DiscreteRunner& r) { r.step(dt); return r.y()[0]; }, n);
  } else if (f.model_type == "RhythmicDMP") {
    ns = best_ns([&] { return dmpkit::RhythmicRunner(f.rhythmic); },
                   [&](dmpkit::RhythmicRunner& r) { r.step(dt); return r.y()[0]; }, n);
  } else if (f.model_type == "CartesianDMP") {
    ns = best_ns([&] { return dmpkit::CartesianRunner(f.cartesian); },
                   [&](dmpkit::CartesianRunner& r) { return r.step(dt).position[0]; }, n);
  } else {
    ns = best_ns([&] { return dmpkit::PeriodicCartesianRunner(f.periodic); },
                   [&](dmpkit::PeriodicCartesianRunner& r) { return r.step(dt).position[0]; }, n);
  }
  std::printf("%s %.1f ns/step\n", f.model_type.c_str(), ns);
  return 0;
}
