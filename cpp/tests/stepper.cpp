// The C++ stepper that tests/test_cpp_runner.py compares with dmpkit's Python runners.
//
//   dmpkit_stepper MODEL.json SCENARIO DT N_STEPS OUT.txt
//
// Loads the model file, starts its runner (defaults: the demonstration's start, goal, duration,
// period), takes N_STEPS steps and writes one line per state (the start and every step) of
// 17-digit numbers: t, then y, yd, ydd (joint models) or position, orientation, velocity,
// angular velocity, acceleration, angular acceleration (pose models). SCENARIO "free" steps with
// a fixed dt; "modulated" varies dt and changes the goal, duration, amplitude, baseline, period,
// coupling and phase stopping on the schedule below (mirrored by the Python test). The heap
// allocations made inside step() are counted (global operator new is replaced) and printed as
// "allocations_in_steps N".
#include <cstdio>
#include <cstdlib>
#include <new>
#include <string>
#include <vector>

#include "dmpkit/dmpkit.hpp"

#if defined(__GNUC__) && !defined(__clang__)
// The replaced operator new below allocates with malloc, so free is its matching release.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
#endif

static bool g_counting = false;
static long g_allocations = 0;

void* operator new(std::size_t size) {
  if (g_counting) ++g_allocations;
  void* p = std::malloc(size ? size : 1);
  if (!p) throw std::bad_alloc();
  return p;
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

namespace {

// The step length of step k: fixed, or varied (1, 1.5, 0.75 times dt in turn).
double step_length(const std::string& scenario, double dt, int k) {
  if (scenario != "modulated") return dt;
  static const double factors[3] = {1.0, 1.5, 0.75};
  return dt * factors[k % 3];
}

bool in(int k, int lo, int hi) { return k >= lo && k < hi; }

void push_pose(std::vector<double>& out, double t, const dmpkit::CartesianState& s) {
  out.push_back(t);
  for (double x : s.position) out.push_back(x);
  for (double x : s.orientation) out.push_back(x);
  for (double x : s.velocity) out.push_back(x);
  for (double x : s.angular_velocity) out.push_back(x);
  for (double x : s.acceleration) out.push_back(x);
  for (double x : s.angular_acceleration) out.push_back(x);
}

template <class R>
void push_joint(std::vector<double>& out, const R& r) {
  out.push_back(r.t());
  for (double x : r.y()) out.push_back(x);
  for (double x : r.yd()) out.push_back(x);
  for (double x : r.ydd()) out.push_back(x);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 6) {
    std::fprintf(stderr, "usage: %s MODEL.json SCENARIO DT N_STEPS OUT.txt\n", argv[0]);
    return 2;
  }
  const std::string scenario = argv[2];
  const double dt = std::strtod(argv[3], nullptr);
  const int n = std::atoi(argv[4]);
  if (scenario != "free" && scenario != "modulated") {
    std::fprintf(stderr, "unknown scenario %s\n", scenario.c_str());
    return 2;
  }
  const bool mod = scenario == "modulated";
  std::vector<double> out;
  std::size_t width = 0;
  try {
    dmpkit::ModelFile file = dmpkit::load_model(argv[1]);
    if (file.model_type == "DiscreteDMP") {
      const auto& m = file.discrete;
      dmpkit::DiscreteOptions o;
      o.filter_changes = mod;
      dmpkit::DiscreteRunner r(m, o);
      width = 1 + 3 * m.n_dof;
      out.reserve(width * static_cast<std::size_t>(n + 1));
      std::vector<double> goal(m.n_dof), coupling(m.n_dof), measured(m.n_dof);
      for (std::size_t j = 0; j < m.n_dof; ++j) {
        goal[j] = m.goal[j] + 0.3 * static_cast<double>(j + 1);
        coupling[j] = 2.0 - static_cast<double>(j);
      }
      push_joint(out, r);
      for (int k = 0; k < n; ++k) {
        dmpkit::DiscreteStepTerms terms;
        if (mod) {
          if (k == 2000) r.set_goal(goal.data());
          if (k == 6000) r.set_duration(1.5 * r.duration());
          if (in(k, 3000, 4000)) terms.coupling = coupling.data();
          if (in(k, 3500, 4500)) terms.phase_coupling = 0.2;
          if (in(k, 5000, 5500)) {
            for (std::size_t j = 0; j < m.n_dof; ++j) measured[j] = r.y()[j] + 0.05;
            terms.measured = measured.data();
            terms.alpha_phase_stop = 10.0;
            terms.alpha_pull = 1.0;
          }
        }
        g_counting = true;
        r.step(step_length(scenario, dt, k), terms);
        g_counting = false;
        push_joint(out, r);
      }
    } else if (file.model_type == "RhythmicDMP") {
      const auto& m = file.rhythmic;
      dmpkit::RhythmicRunner r(m);
      width = 1 + 3 * m.n_dof;
      out.reserve(width * static_cast<std::size_t>(n + 1));
      std::vector<double> amplitude(m.n_dof), baseline(m.n_dof), coupling(m.n_dof);
      for (std::size_t j = 0; j < m.n_dof; ++j) {
        amplitude[j] = 1.5 * m.amplitude[j];
        baseline[j] = m.baseline[j] + 0.2;
        coupling[j] = 3.0 - static_cast<double>(j);
      }
      push_joint(out, r);
      for (int k = 0; k < n; ++k) {
        const double* c = nullptr;
        double pc = 0.0;
        if (mod) {
          if (k == 2000) r.set_amplitude(amplitude.data());
          if (k == 3000) r.set_baseline(baseline.data());
          if (k == 4000) r.set_period(0.8 * r.period());
          if (in(k, 5000, 6000)) c = coupling.data();
          if (in(k, 6000, 7000)) pc = 0.1;
        }
        g_counting = true;
        r.step(step_length(scenario, dt, k), c, pc);
        g_counting = false;
        push_joint(out, r);
      }
    } else if (file.model_type == "CartesianDMP") {
      const auto& m = file.cartesian;
      dmpkit::CartesianOptions o;
      o.filter_changes = mod && !m.similarity;
      dmpkit::CartesianRunner r(m, o);
      width = 20;
      out.reserve(width * static_cast<std::size_t>(n + 1));
      double goal_position[3] = {m.goal_position[0] + 0.1, m.goal_position[1] - 0.05,
                                 m.goal_position[2] + 0.02};
      double turn[3] = {0.1, 0.2, -0.1}, e[4], goal_orientation[4];
      dmpkit::quat::exp(turn, e);
      dmpkit::quat::product(e, m.goal_orientation, goal_orientation);
      double coupling[6] = {1.0, -0.5, 0.2, 0.3, -0.2, 0.1};
      push_pose(out, r.t(), r.state());
      for (int k = 0; k < n; ++k) {
        const double* c = nullptr;
        double pc = 0.0;
        if (mod) {
          if (k == 2000 && !m.similarity) r.set_goal(goal_position, goal_orientation);
          if (in(k, 3000, 4000)) c = coupling;
          if (in(k, 3500, 4500)) pc = 0.2;
        }
        g_counting = true;
        r.step(step_length(scenario, dt, k), c, pc);
        g_counting = false;
        push_pose(out, r.t(), r.state());
      }
    } else if (file.model_type == "PeriodicCartesianDMP") {
      dmpkit::PeriodicCartesianRunner r(file.periodic);
      width = 20;
      out.reserve(width * static_cast<std::size_t>(n + 1));
      double coupling[6] = {1.0, -0.5, 0.2, 0.3, -0.2, 0.1};
      push_pose(out, r.t(), r.state());
      for (int k = 0; k < n; ++k) {
        const double* c = mod && in(k, 3000, 4000) ? coupling : nullptr;
        g_counting = true;
        r.step(step_length(scenario, dt, k), c);
        g_counting = false;
        push_pose(out, r.t(), r.state());
      }
    }
  } catch (const std::exception& e) {
    g_counting = false;
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  std::FILE* f = std::fopen(argv[5], "w");
  if (!f) {
    std::fprintf(stderr, "cannot write %s\n", argv[5]);
    return 1;
  }
  for (std::size_t i = 0; i < out.size(); ++i)
    std::fprintf(f, (i + 1) % width == 0 ? "%.17g\n" : "%.17g ", out[i]);
  std::fclose(f);
  std::printf("allocations_in_steps %ld\n", g_allocations);
  return 0;
}
