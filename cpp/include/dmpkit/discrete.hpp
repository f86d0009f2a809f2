// dmpkit C++ runner: a discrete DMP stepped online (dmpkit.primitives.discrete_runner).
//
// Every formulation of dmpkit.primitives.formulations, written as one linear transformation
// system per DOF (Schaal 2006; Ijspeert et al. 2013; Hoffmann et al. 2009),
//
//   tau dy/dt = z + u_y,   tau dz/dt = alpha_z (beta_z (g - y) - z) + u_z,
//   u = gate A Phi(s) + c s (g - y0),   Phi(s) = sum_i psi_i(s) w_i / sum_i psi_i(s),
//
// with the forcing in the velocity (schaal2003) or the acceleration equation. The phase is
// advanced exactly; the forcing is evaluated at both ends of the step with its analytic rate and
// the step integrated exactly with the forcing and the goal held as cubic Hermite polynomials, as
// the Python runner does. The coupling terms and phase stopping of Ijspeert et al. (2013), the
// goal filter and goal, duration and state changes between steps are supported.
//
// Real time: every buffer is allocated in the constructor. step() allocates nothing; it computes
// the step's matrix exponentials only when dt or tau changed since the last step (on the stack,
// a few microseconds), and throws std::invalid_argument only for a bad dt.
#pragma once

#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "linear.hpp"
#include "model.hpp"

namespace dmpkit {

constexpr double kMinExponent = -40.0;  // kernel exponents are floored here, as in dmpkit
constexpr double kRelevance = 37.0;     // kernels this far below the largest are skipped

// The canonical system: exponential (tau dx/dt = -alpha x, x(0) = 1; phase and gate x), or the
// second-order system of Schaal (2006), Eq. 5, with goal 1 (phase x, gate v, from rest at 0).
struct PhaseSystem {
  std::size_t n = 1;
  double a[2][2] = {{0, 0}, {0, 0}};
  double b[2] = {0, 0};
  std::size_t gate = 0;
  double alpha = 0;

  static PhaseSystem make(Formulation f, double alpha_phase) {
    PhaseSystem p;
    p.alpha = alpha_phase;
    if (f == Formulation::Schaal2003) {
      double ab = alpha_phase * (alpha_phase / 4.0);
      p.n = 2;
      p.a[0][0] = 0.0;
      p.a[0][1] = 1.0;
      p.a[1][0] = -ab;
      p.a[1][1] = -alpha_phase;
      p.b[1] = ab;
      p.gate = 1;
    } else {
      p.n = 1;
      p.a[0][0] = -alpha_phase;
    }
    return p;
  }

  void initial(double* x) const {
    x[0] = n == 2 ? 0.0 : 1.0;
    x[1] = 0.0;
  }

  // tau such that the phase has covered `fraction` of its way at `duration`.
  double tau_for(double duration, double fraction) const {
    if (n == 1) return alpha * duration / std::log(1.0 / (1.0 - fraction));
    // Critical damping: (1 + u) e^{-u} = 1 - fraction, u > 0 (Newton on log(1 + u) - u).
    double target = std::log(1.0 - fraction), u = 5.0;
    for (int i = 0; i < 100; ++i) {
      double f = std::log1p(u) - u - target;
      double next = u - f / (-u / (1.0 + u));
      if (next == u) break;
      u = next;
    }
    return alpha * duration / (2.0 * u);
  }

  void rates(const double* x, double tau, double coupling, double* out) const {
    for (std::size_t r = 0; r < n; ++r) {
      double d = b[r];
      double acc = 0.0;
      for (std::size_t c = 0; c < n; ++c) acc += x[c] * a[r][c];
      d = acc + b[r];
      if (r == 0) d += coupling;
      out[r] = d / tau;
    }
  }

  // The exact transition over h = dt / tau: x1 = phi x0 + offset.
  void transition(double h, double phi[2][2], double offset[2]) const {
    double bm[2][3] = {{b[0], 0, 0}, {b[1], 0, 0}};
    linear::Propagators p = linear::hermite_step(n, 1, a, bm, h);
    for (std::size_t r = 0; r < n; ++r) {
      for (std::size_t c = 0; c < n; ++c) phi[r][c] = p.phi[r][c];
      offset[r] = p.gamma[r][0] + p.gamma[r][2];
    }
  }
};

// Options of a movement; empty vectors and zeros take the model's own values.
struct DiscreteOptions {
  std::vector<double> start;           // D, default the demonstration's
  std::vector<double> start_velocity;  // D, default the demonstration's at the replay's speed
  std::vector<double> goal;            // D, default the demonstration's
  double duration = 0.0;               // s, default the demonstration's
  bool filter_changes = false;         // move set_goal's goal through the goal filter
  double alpha_filter = 0.0;           // the filter's gain, default the model's alpha_goal
};

// Optional terms of one step (null pointers: none).
struct DiscreteStepTerms {
  const double* coupling = nullptr;  // D: C_t added to tau dz/dt, held over the step
  double phase_coupling = 0.0;       // C_c added to tau dx/dt
  const double* measured = nullptr;  // D: measured position for phase stopping
  double alpha_phase_stop = 0.0;     // the phase runs slower by 1 + alpha_phase_stop |y~ - y|^2
  double alpha_pull = 0.0;           // alpha_pull (y~ - y) added to tau dy/dt
};

class DiscreteRunner {
 public:
  explicit DiscreteRunner(const DiscreteModel& model, const DiscreteOptions& options = {})
      : m_(model), n_(model.n_dof), k_(model.n_basis) {
    if (n_ == 0 || k_ == 0) throw std::invalid_argument("model: no DOF or no kernels");
    sys_ = PhaseSystem::make(m_.formulation, m_.alpha_phase);
    velocity_form_ = m_.formulation == Formulation::Schaal2003;
    amplitude_scaled_ = velocity_form_ || m_.formulation == Formulation::Ijspeert2013;
    stiffness_ = m_.alpha_z * m_.beta_z;
    spring_ = m_.formulation == Formulation::Hoffmann2009 ? -stiffness_ : 0.0;
    transport_ = m_.formulation == Formulation::MinJerk;
    goal_gain_ = options.alpha_filter > 0.0 ? options.alpha_filter : m_.alpha_goal;
    filter_ = options.filter_changes;
    duration_ = options.duration > 0.0 ? options.duration : m_.duration;
    for (auto* v : {&y_, &z_, &u_, &du_, &yd_, &ydd_, &goal_, &stage_, &target_, &start_,
                    &span_, &amp_, &still_, &u1_, &du1_, &goal1_, &dgoal0_, &dgoal1_, &pull_,
                    &shape_, &dshape_, &span_w_})
      v->assign(n_, 0.0);
    start_ = pick(options.start, m_.start, "start");
    std::vector<double> goal = pick(options.goal, m_.goal, "goal");
    goal_ = stage_ = target_ = goal;
    std::vector<double> v0(n_);
    if (options.start_velocity.empty()) {
      for (std::size_t j = 0; j < n_; ++j)
        v0[j] = m_.start_velocity[j] * (m_.duration / duration_);
    } else {
      v0 = pick(options.start_velocity, m_.start_velocity, "start_velocity");
    }
    tau_ = sys_.tau_for(duration_, m_.convergence);
    sys_.initial(phase_);
    set_span(goal_);
    forcing_now(tau_, 0.0, nullptr);
    for (std::size_t j = 0; j < n_; ++j) {
      y_[j] = start_[j];
      z_[j] = tau_ * v0[j] - (velocity_form_ ? u_[j] : 0.0);
      double uy = velocity_form_ ? u_[j] : 0.0, duy = velocity_form_ ? du_[j] : 0.0;
      double uz = velocity_form_ ? 0.0 : u_[j];
      yd_[j] = (z_[j] + uy) / tau_;
      double zd = (m_.alpha_z * (m_.beta_z * (goal_[j] - y_[j]) - z_[j]) + uz) / tau_;
      ydd_[j] = (zd + duy) / tau_;
    }
  }

  std::size_t n_dof() const { return n_; }
  double t() const { return t_; }
  double tau() const { return tau_; }
  double duration() const { return duration_; }
  double phase() const { return phase_[0]; }
  const std::vector<double>& y() const { return y_; }
  const std::vector<double>& z() const { return z_; }
  const std::vector<double>& yd() const { return yd_; }
  const std::vector<double>& ydd() const { return ydd_; }
  const std::vector<double>& goal() const { return goal_; }
  const std::vector<double>& goal_target() const { return target_; }
  const std::vector<double>& start_position() const { return start_; }

  // Move the goal (D values); with filter_changes it is approached through the goal filter.
  void set_goal(const double* goal) {
    for (std::size_t j = 0; j < n_; ++j) target_[j] = finite(goal[j], "goal");
    if (!filter_) {
      goal_ = target_;
      set_span(goal_);
    }
    rates_valid_ = false;
  }

  // Change the duration: tau is rescaled, the planned velocity stays continuous.
  void set_duration(double duration) {
    if (!(duration > 0.0 && std::isfinite(duration)))
      throw std::invalid_argument("duration must be > 0 and finite");
    double tau = sys_.tau_for(duration, m_.convergence);
    for (std::size_t j = 0; j < n_; ++j) {
      double uy = velocity_form_ ? u_[j] : 0.0;
      z_[j] = (z_[j] + uy) * (tau / tau_) - uy;
    }
    tau_ = tau;
    duration_ = duration;
    rates_valid_ = false;
  }

  // Overwrite the planned position (and velocity, if not null), e.g. with the measured state.
  void set_state(const double* y, const double* yd = nullptr) {
    for (std::size_t j = 0; j < n_; ++j) finite(y[j], "y");
    if (yd)
      for (std::size_t j = 0; j < n_; ++j) finite(yd[j], "yd");
    for (std::size_t j = 0; j < n_; ++j) {
      y_[j] = y[j];
      if (yd) {
        z_[j] = tau_ * yd[j] - (velocity_form_ ? u_[j] : 0.0);
        yd_[j] = yd[j];
      }
    }
  }

  // Advance by dt (> 0, may change from step to step); the new plan is y(), yd(), ydd().
  void step(double dt, const DiscreteStepTerms& terms = {}) {
    if (!(dt > 0.0 && dt < INFINITY)) throw std::invalid_argument("dt must be > 0 and finite");
    double tau_phase = tau_;
    bool pull = false;
    if (terms.measured) {
      double e2 = 0.0;
      for (std::size_t j = 0; j < n_; ++j) {
        double e = terms.measured[j] - y_[j];
        e2 += e * e;
        pull_[j] = terms.alpha_pull * e;
      }
      tau_phase = tau_ * (1.0 + terms.alpha_phase_stop * e2);
      pull = true;
    }
    const double cc = terms.phase_coupling;
    bool moving = filter_ && goal_moving();
    if (moving) {
      // Exact solution of the two cascaded first-order stages over the step.
      double rate = goal_gain_ / tau_, decay = std::exp(-rate * dt);
      double worst = 0.0, scale = 0.0;
      for (std::size_t j = 0; j < n_; ++j) {
        double stage0 = stage_[j] - target_[j], lag0 = goal_[j] - target_[j];
        double stage1 = stage0 * decay, lag1 = (lag0 + stage0 * (rate * dt)) * decay;
        worst = std::fmax(worst, std::fabs(lag1) + std::fabs(stage1));
        scale = std::fmax(scale, std::fabs(target_[j]));
        dgoal0_[j] = rate * (stage0 - lag0);
        goal1_[j] = lag1;    // kept as offsets until `settled` is known
        dgoal1_[j] = stage1;
      }
      bool settled = worst <= 1e-13 * (1.0 + scale);
      for (std::size_t j = 0; j < n_; ++j) {
        double lag1 = goal1_[j], stage1 = dgoal1_[j];
        goal1_[j] = settled ? target_[j] : target_[j] + lag1;
        stage_[j] = settled ? target_[j] : target_[j] + stage1;
        dgoal1_[j] = settled ? 0.0 : rate * (stage1 - lag1);
      }
      forcing_at(phase_, goal_.data(), dgoal0_.data(), tau_phase, cc, u_.data(), du_.data());
    } else {
      goal1_ = goal_;
      if (!(rates_valid_ && rates_tau_ == tau_phase && rates_cc_ == cc))
        forcing_at(phase_, goal_.data(), nullptr, tau_phase, cc, u_.data(), du_.data());
    }
    // The phase, exactly (with the coupling held over the step).
    double phi[2][2], offset[2];
    phase_transition(dt / tau_phase, phi, offset);
    double x1[2] = {0.0, 0.0};
    for (std::size_t r = 0; r < sys_.n; ++r) {
      double acc = 0.0;
      for (std::size_t c = 0; c < sys_.n; ++c) acc += phi[r][c] * phase_[c];
      x1[r] = acc + offset[r];
    }
    if (cc != 0.0) {
      // + (phi - I) A^{-1} e_0 C_c
      double sol[2];
      if (sys_.n == 1) {
        sol[0] = 1.0 / sys_.a[0][0];
      } else {
        sol[0] = -sys_.a[1][1] / sys_.a[1][0];
        sol[1] = 1.0;
      }
      for (std::size_t r = 0; r < sys_.n; ++r) {
        double acc = 0.0;
        for (std::size_t c = 0; c < sys_.n; ++c) acc += (phi[r][c] - (r == c ? 1.0 : 0.0)) * sol[c];
        x1[r] += acc * cc;
      }
    }
    if (moving) set_span(goal1_);
    forcing_at(x1, goal1_.data(), moving ? dgoal1_.data() : nullptr, tau_phase, cc, u1_.data(),
               du1_.data());
    ensure_map(dt);
    const std::size_t f0 = velocity_form_ ? linear::kUyP0 : linear::kUzP0;
    for (std::size_t j = 0; j < n_; ++j) {
      double v[14] = {0};
      v[linear::kY] = y_[j];
      v[linear::kZ] = z_[j];
      v[f0] = u_[j];
      v[f0 + 1] = du_[j];
      v[f0 + 2] = u1_[j];
      v[f0 + 3] = du1_[j];
      if (pull) {
        v[linear::kUyP0] += pull_[j];
        v[linear::kUyP1] += pull_[j];
      }
      if (terms.coupling) {
        v[linear::kUzP0] += terms.coupling[j];
        v[linear::kUzP1] += terms.coupling[j];
      }
      if (moving) {
        v[linear::kGP0] = goal_[j];
        v[linear::kGM0] = dgoal0_[j];
        v[linear::kGP1] = goal1_[j];
        v[linear::kGM1] = dgoal1_[j];
      } else {
        v[linear::kGP0] = goal_[j];
        v[linear::kGP1] = goal_[j];
      }
      double out[4];
      for (int r = 0; r < 4; ++r) {
        double acc = 0.0;
        for (int c = 0; c < 14; ++c) acc += map_.m[r][c] * v[c];
        out[r] = acc;
      }
      y_[j] = out[0];
      z_[j] = out[1];
      yd_[j] = out[2];
      ydd_[j] = out[3];
    }
    goal_ = goal1_;
    phase_[0] = x1[0];
    phase_[1] = x1[1];
    u_.swap(u1_);
    du_.swap(du1_);
    rates_valid_ = !moving;
    rates_tau_ = tau_phase;
    rates_cc_ = cc;
    t_ += dt;
  }

 private:
  DiscreteModel m_;
  std::size_t n_, k_;
  PhaseSystem sys_;
  bool velocity_form_ = false, amplitude_scaled_ = false, transport_ = false, filter_ = false;
  double stiffness_ = 0, spring_ = 0, goal_gain_ = 0, tau_ = 0, duration_ = 0, t_ = 0;
  double phase_[2] = {0, 0};
  std::vector<double> y_, z_, u_, du_, yd_, ydd_, goal_, stage_, target_, start_, span_, amp_,
      still_, u1_, du1_, goal1_, dgoal0_, dgoal1_, pull_, shape_, dshape_, span_w_;
  bool rates_valid_ = false;
  double rates_tau_ = 0, rates_cc_ = 0;
  bool map_valid_ = false;
  double map_dt_ = 0, map_tau_ = 0;
  linear::StepMap map_{};
  bool phase_valid_ = false;
  double phase_h_ = 0, phase_phi_[2][2] = {{0, 0}, {0, 0}}, phase_offset_[2] = {0, 0};

  static double finite(double x, const char* name) {
    if (!std::isfinite(x)) throw std::invalid_argument(std::string(name) + " must be finite");
    return x;
  }

  std::vector<double> pick(const std::vector<double>& given, const std::vector<double>& fallback,
                           const char* name) const {
    if (given.empty()) return fallback;
    if (given.size() != n_)
      throw std::invalid_argument(std::string(name) + " must have " + std::to_string(n_) +
                                  " entries, got " + std::to_string(given.size()));
    for (double x : given) finite(x, name);
    return given;
  }

  bool goal_moving() const {
    for (std::size_t j = 0; j < n_; ++j)
      if (goal_[j] != target_[j] || stage_[j] != target_[j]) return true;
    return false;
  }

  void set_span(const std::vector<double>& goal) {
    for (std::size_t j = 0; j < n_; ++j) {
      span_[j] = goal[j] - start_[j];
      amp_[j] = amplitude_scaled_ ? span_[j] : stiffness_;
      // minjerk: the weights of DOF j are w_j + (g_j - y0_j) / (alpha_z beta_z) v.
      span_w_[j] = transport_ ? span_[j] / stiffness_ : 0.0;
    }
  }

  void phase_transition(double h, double phi[2][2], double offset[2]) {
    if (!(phase_valid_ && phase_h_ == h)) {
      sys_.transition(h, phase_phi_, phase_offset_);
      phase_h_ = h;
      phase_valid_ = true;
    }
    for (int r = 0; r < 2; ++r) {
      offset[r] = phase_offset_[r];
      for (int c = 0; c < 2; ++c) phi[r][c] = phase_phi_[r][c];
    }
  }

  void ensure_map(double dt) {
    if (!(map_valid_ && map_dt_ == dt && map_tau_ == tau_)) {
      map_ = linear::step_map(m_.alpha_z, m_.beta_z, tau_, dt);
      map_dt_ = dt;
      map_tau_ = tau_;
      map_valid_ = true;
    }
  }

  void forcing_now(double tau_phase, double cc, const double* dgoal) {
    forcing_at(phase_, goal_.data(), dgoal, tau_phase, cc, u_.data(), du_.data());
    rates_valid_ = dgoal == nullptr;
    rates_tau_ = tau_phase;
    rates_cc_ = cc;
  }

  // The forcing input and its rate at the phase state x (amplitude and span of the current
  // goal: set_span), for the goal's rate dgoal (null: fixed goal).
  void forcing_at(const double* x, const double* goal, const double* dgoal, double tau_phase,
                  double cc, double* u, double* du) {
    (void)goal;
    double rates[2] = {0.0, 0.0};
    sys_.rates(x, tau_phase, cc, rates);
    const double s = x[0], ds = rates[0], gate = x[sys_.gate], dgate = rates[sys_.gate];
    double total = 0.0, dtotal = 0.0, tr = 0.0, dtr = 0.0;
    for (std::size_t j = 0; j < n_; ++j) shape_[j] = dshape_[j] = 0.0;
    // Kernels below exp(-kRelevance) of the largest change no digit of the normalised average
    // and are skipped, as in dmpkit's online step; where every kernel is near the floor, all
    // count (each at least exp(kMinExponent)).
    double highest = kMinExponent;
    for (std::size_t i = 0; i < k_; ++i) {
      double d = s - m_.centres[i];
      highest = std::fmax(highest, -m_.widths[i] * d * d);
    }
    const double cutoff = highest - kRelevance >= kMinExponent ? highest - kRelevance : -INFINITY;
    for (std::size_t i = 0; i < k_; ++i) {
      double d = s - m_.centres[i];
      double exponent = -m_.widths[i] * d * d;
      if (exponent < cutoff) continue;
      double psi = std::exp(std::fmax(exponent, kMinExponent));
      double dpsi = (-2.0 * m_.widths[i]) * d * psi;
      total += psi;
      dtotal += dpsi;
      for (std::size_t j = 0; j < n_; ++j) {
        double w = m_.weights[j * k_ + i];
        shape_[j] += psi * w;
        dshape_[j] += dpsi * w;
      }
      if (transport_) {
        tr += psi * m_.transport[i];
        dtr += dpsi * m_.transport[i];
      }
    }
    const double ar = amplitude_scaled_ ? 1.0 : 0.0;
    const double carried = transport_ ? gate * (tr / total) : 0.0;
    for (std::size_t j = 0; j < n_; ++j) {
      double acc = shape_[j], dacc = dshape_[j];
      if (transport_) {
        acc += span_w_[j] * tr;
        dacc += span_w_[j] * dtr;
      }
      double shape = acc / total;
      double dshape = (dacc - shape * dtotal) / total;
      double dg = dgoal ? dgoal[j] : 0.0;
      u[j] = gate * amp_[j] * shape + spring_ * s * span_[j];
      du[j] = amp_[j] * (dgate * shape + gate * ds * dshape) + ar * gate * dg * shape +
              spring_ * (ds * span_[j] + s * dg);
      if (transport_ && dgoal) du[j] += carried * dg;
    }
  }
};

}  // namespace dmpkit
