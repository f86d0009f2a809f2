// dmpkit C++ runner: a rhythmic DMP stepped online (dmpkit.primitives.rhythmic_runner).
//
// The rhythmic DMP of Ijspeert et al. (2013), Eq. 2.9-2.11, per DOF j on the phase
// phi_j = m_j phi + delta_j of the shared phase tau dphi/dt = 1 + C_c:
//
//   tau dy/dt = z,   tau dz/dt = alpha_z (beta_z (g - y) - z) + r Phi(phi_j) + C_t,
//   Phi(phi) = sum_i psi_i w_i / sum_i psi_i,   psi_i = exp(h_i (cos(phi - c_i) - 1)),
//
// stepped exactly with the forcing held as a cubic Hermite polynomial over each step. The
// period, amplitude r and baseline g may change between steps: a new period rescales z so the
// velocity is continuous, a new amplitude or baseline is approached through the first-order
// filter tau dr/dt = alpha (R - r) (solved exactly) unless filter_changes is off.
//
// Real time: every buffer is allocated in the constructor; step() allocates nothing and
// computes the step map's exponential only when dt or the period changed.
#pragma once

#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "linear.hpp"
#include "model.hpp"

namespace dmpkit {

constexpr double kTwoPi = 6.283185307179586;

struct RhythmicOptions {
  double period = 0.0;              // s, default the demonstration's
  std::vector<double> amplitude;    // D (> 0), default the demonstration's
  std::vector<double> baseline;     // D, default the demonstration's
  double phase = 0.0;               // initial shared phase (rad)
  std::vector<double> phase_offsets;  // D, default 0
  std::vector<double> start;          // D, default on the limit cycle at `phase`
  std::vector<double> start_velocity;  // D, default on the limit cycle at `phase`
  bool filter_changes = true;
  double alpha_filter = 0.0;  // default alpha_z / 2
};

class RhythmicRunner {
 public:
  explicit RhythmicRunner(const RhythmicModel& model, const RhythmicOptions& options = {})
      : m_(model), n_(model.n_dof), k_(model.n_basis) {
    if (n_ == 0 || k_ == 0) throw std::invalid_argument("model: no DOF or no kernels");
    double period = options.period > 0.0 ? options.period : m_.period;
    tau_ = period / kTwoPi;
    alpha_filter_ = options.filter_changes
                        ? (options.alpha_filter > 0.0 ? options.alpha_filter : m_.alpha_z / 2.0)
                        : 0.0;
    r_ = pick(options.amplitude, m_.amplitude, "amplitude", true);
    g_ = pick(options.baseline, m_.baseline, "baseline", false);
    r_target_ = r_;
    g_target_ = g_;
    offsets_ = pick(options.phase_offsets, std::vector<double>(n_, 0.0), "phase_offsets", false);
    cos_c_.resize(k_);
    sin_c_.resize(k_);
    for (std::size_t i = 0; i < k_; ++i) {
      cos_c_[i] = std::cos(m_.centres[i]);
      sin_c_[i] = std::sin(m_.centres[i]);
    }
    for (auto* v : {&y_, &z_, &yd_, &ydd_, &f_, &shape_, &dshape_, &shape1_, &dshape1_, &r1_,
                    &dr0_, &dr1_, &g1_, &dg0_, &dg1_, &coupling_})
      v->assign(n_, 0.0);
    psi_.assign(k_, 0.0);
    dpsi_.assign(k_, 0.0);
    if (!std::isfinite(options.phase)) throw std::invalid_argument("phase must be finite");
    double phase = std::fmod(options.phase, kTwoPi);
    if (phase < 0.0) phase += kTwoPi;
    if (phase >= kTwoPi) phase = 0.0;
    cycles_ = static_cast<long>(std::floor(phase / kTwoPi));
    phase_ = phase - kTwoPi * static_cast<double>(cycles_);
    std::vector<double> y0, yd0;
    if (options.start.empty() || options.start_velocity.empty()) limit_cycle(phase_, y0, yd0);
    if (!options.start.empty()) y0 = pick(options.start, y0, "start", false);
    if (!options.start_velocity.empty())
      yd0 = pick(options.start_velocity, yd0, "start_velocity", false);
    for (std::size_t j = 0; j < n_; ++j) {
      y_[j] = y0[j];
      z_[j] = tau_ * yd0[j];
    }
    refresh();
  }

  std::size_t n_dof() const { return n_; }
  double t() const { return t_; }
  double tau() const { return tau_; }
  double period() const { return kTwoPi * tau_; }
  double phase() const { return phase_; }  // wrapped to [0, 2 pi)
  double total_phase() const { return phase_ + kTwoPi * static_cast<double>(cycles_); }
  const std::vector<double>& y() const { return y_; }
  const std::vector<double>& z() const { return z_; }
  const std::vector<double>& yd() const { return yd_; }
  const std::vector<double>& ydd() const { return ydd_; }
  const std::vector<double>& amplitude() const { return r_; }
  const std::vector<double>& baseline() const { return g_; }

  // Change the period (s), keeping position and velocity continuous.
  void set_period(double period) {
    if (!(period > 0.0 && std::isfinite(period)))
      throw std::invalid_argument("period must be > 0 and finite");
    double tau = period / kTwoPi;
    if (tau == tau_) return;
    for (std::size_t j = 0; j < n_; ++j) z_[j] *= tau / tau_;
    tau_ = tau;
    refresh();
  }

  // Move the amplitude (D values > 0): the filter's target, or at once without the filter.
  void set_amplitude(const double* amplitude) {
    for (std::size_t j = 0; j < n_; ++j)
      if (!(amplitude[j] > 0.0 && std::isfinite(amplitude[j])))
        throw std::invalid_argument("amplitude must be > 0 and finite");
    for (std::size_t j = 0; j < n_; ++j) r_target_[j] = amplitude[j];
    r_moving_ = alpha_filter_ > 0.0;
    if (!r_moving_) {
      r_ = r_target_;
      refresh();
    }
  }

  // Move the baseline (D values): the filter's target, or at once without the filter.
  void set_baseline(const double* baseline) {
    for (std::size_t j = 0; j < n_; ++j)
      if (!std::isfinite(baseline[j])) throw std::invalid_argument("baseline must be finite");
    for (std::size_t j = 0; j < n_; ++j) g_target_[j] = baseline[j];
    g_moving_ = alpha_filter_ > 0.0;
    if (!g_moving_) {
      g_ = g_target_;
      refresh();
    }
  }

  // Overwrite the position (and velocity, if not null), e.g. with a measured state.
  void set_state(const double* y, const double* yd = nullptr) {
    for (std::size_t j = 0; j < n_; ++j)
      if (!std::isfinite(y[j]) || (yd && !std::isfinite(yd[j])))
        throw std::invalid_argument("y and yd must be finite");
    for (std::size_t j = 0; j < n_; ++j) {
      y_[j] = y[j];
      if (yd) z_[j] = tau_ * yd[j];
    }
    refresh();
  }

  // Advance by dt (> 0); coupling (D, may be null) is added to tau dz/dt, phase_coupling to
  // tau dphi/dt, both held over the step.
  void step(double dt, const double* coupling = nullptr, double phase_coupling = 0.0) {
    if (!(dt > 0.0 && dt < INFINITY)) throw std::invalid_argument("dt must be > 0 and finite");
    const double rate = (1.0 + phase_coupling) / tau_;
    const bool rm = r_moving_, gm = g_moving_;
    filtered(r_, r_target_, rm, dt, dr0_, r1_, dr1_);
    filtered(g_, g_target_, gm, dt, dg0_, g1_, dg1_);
    if (!shape_valid_) shape_at(phase_, shape_, dshape_);
    const double new_phase = phase_ + dt * rate;
    shape_at(new_phase, shape1_, dshape1_);
    ensure_map(dt);
    const auto& M = map_.m;
    for (std::size_t j = 0; j < n_; ++j) {
      double c = coupling ? coupling[j] : 0.0;
      double f0 = r_[j] * shape_[j], f1 = r1_[j] * shape1_[j];
      double df0 = r_[j] * dshape_[j] * rate, df1 = r1_[j] * dshape1_[j] * rate;
      if (rm) {
        df0 += dr0_[j] * shape_[j];
        df1 += dr1_[j] * shape1_[j];
      }
      if (coupling) {
        f0 += c;
        f1 += c;
      }
      double v[14] = {0};
      v[linear::kY] = y_[j];
      v[linear::kZ] = z_[j];
      v[linear::kUzP0] = f0;
      v[linear::kUzM0] = df0;
      v[linear::kUzP1] = f1;
      v[linear::kUzM1] = df1;
      v[linear::kGP0] = g_[j];
      v[linear::kGP1] = g1_[j];
      if (gm) {
        v[linear::kGM0] = dg0_[j];
        v[linear::kGM1] = dg1_[j];
      }
      double out[4];
      for (int r = 0; r < 4; ++r) {
        double acc = 0.0;
        for (int q = 0; q < 14; ++q) acc += M[r][q] * v[q];
        out[r] = acc;
      }
      y_[j] = out[0];
      z_[j] = out[1];
      yd_[j] = out[2];
      ydd_[j] = out[3];
      f_[j] = f1 - c;
      coupling_[j] = c;
    }
    if (rm) {
      r_ = r1_;
      bool same = true;
      for (std::size_t j = 0; j < n_; ++j) same = same && r_[j] == r_target_[j];
      r_moving_ = !same;
    }
    if (gm) {
      g_ = g1_;
      bool same = true;
      for (std::size_t j = 0; j < n_; ++j) same = same && g_[j] == g_target_[j];
      g_moving_ = !same;
    }
    shape_.swap(shape1_);
    dshape_.swap(dshape1_);
    shape_valid_ = true;
    double p = new_phase;
    if (p >= kTwoPi || p < 0.0) {
      long wraps = static_cast<long>(std::floor(p / kTwoPi));
      p -= kTwoPi * static_cast<double>(wraps);
      cycles_ += wraps;
    }
    phase_ = p;
    t_ += dt;
  }

 private:
  RhythmicModel m_;
  std::size_t n_, k_;
  double tau_ = 0, alpha_filter_ = 0, phase_ = 0, t_ = 0;
  long cycles_ = 0;
  bool r_moving_ = false, g_moving_ = false, shape_valid_ = false;
  std::vector<double> r_, g_, r_target_, g_target_, offsets_, cos_c_, sin_c_, psi_, dpsi_;
  std::vector<double> y_, z_, yd_, ydd_, f_, shape_, dshape_, shape1_, dshape1_, r1_, dr0_, dr1_,
      g1_, dg0_, dg1_, coupling_;
  bool map_valid_ = false;
  double map_dt_ = 0, map_tau_ = 0;
  linear::StepMap map_{};

  std::vector<double> pick(const std::vector<double>& given, const std::vector<double>& fallback,
                           const char* name, bool positive) const {
    if (given.empty()) return fallback;
    if (given.size() != n_)
      throw std::invalid_argument(std::string(name) + " must have " + std::to_string(n_) +
                                  " entries, got " + std::to_string(given.size()));
    for (double x : given)
      if (!std::isfinite(x) || (positive && !(x > 0.0)))
        throw std::invalid_argument(std::string(name) + (positive ? " must be > 0 and finite"
                                                                  : " must be finite"));
    return given;
  }

  void ensure_map(double dt) {
    if (!(map_valid_ && map_dt_ == dt && map_tau_ == tau_)) {
      map_ = linear::step_map(m_.alpha_z, m_.beta_z, tau_, dt);
      map_dt_ = dt;
      map_tau_ = tau_;
      map_valid_ = true;
    }
  }

  // Exact first-order filter over dt: rate at the start, value and rate at the end.
  void filtered(const std::vector<double>& value, const std::vector<double>& target, bool moving,
                double dt, std::vector<double>& d0, std::vector<double>& v1,
                std::vector<double>& d1) const {
    if (!moving) {
      v1 = value;
      return;
    }
    double rate = alpha_filter_ / tau_, decay = std::exp(-rate * dt);
    for (std::size_t j = 0; j < n_; ++j) {
      d0[j] = rate * (target[j] - value[j]);
      v1[j] = target[j] + (value[j] - target[j]) * decay;
      d1[j] = d0[j] * decay;
    }
  }

  // Phi(m_j phi + delta_j) and m_j dPhi/dphi_j of every DOF (DOF on one phase share kernels).
  void shape_at(double phase, std::vector<double>& shape, std::vector<double>& dshape) {
    double last = NAN, total = 1.0, dtotal = 0.0;
    for (std::size_t j = 0; j < n_; ++j) {
      double ratio = m_.frequency_ratios[j];
      double phi = ratio * phase + offsets_[j];
      if (!(phi == last)) {
        total = 0.0;
        dtotal = 0.0;
        double cp = std::cos(phi), sp = std::sin(phi);
        for (std::size_t i = 0; i < k_; ++i) {
          double cos_d = cp * cos_c_[i] + sp * sin_c_[i];
          double sin_d = sp * cos_c_[i] - cp * sin_c_[i];
          psi_[i] = std::exp(m_.widths[i] * (cos_d - 1.0));
          dpsi_[i] = -m_.widths[i] * sin_d * psi_[i];
          total += psi_[i];
          dtotal += dpsi_[i];
        }
        last = phi;
      }
      double acc = 0.0, dacc = 0.0;
      for (std::size_t i = 0; i < k_; ++i) {
        acc += psi_[i] * m_.weights[j * k_ + i];
        dacc += dpsi_[i] * m_.weights[j * k_ + i];
      }
      shape[j] = acc / total;
      dshape[j] = ratio * ((dacc - shape[j] * dtotal) / total);
    }
  }

  // The outputs at the current state (after a change of state or parameters).
  void refresh() {
    shape_at(phase_, shape_, dshape_);
    shape_valid_ = true;
    for (std::size_t j = 0; j < n_; ++j) {
      f_[j] = r_[j] * shape_[j];
      yd_[j] = z_[j] / tau_;
      double zd = (m_.alpha_z * (m_.beta_z * (g_[j] - y_[j]) - z_[j]) + f_[j] + coupling_[j]) / tau_;
      ydd_[j] = zd / tau_;
    }
  }

  // Position and velocity on the limit cycle at `phase`: the periodic orbit x0 = Phi^M x0 + c
  // of the exact one-period map over M = 512 steps (c: the response to one period of forcing
  // from rest), x0 = (I - Phi^M)^{-1} c. Runs once, in the constructor.
  void limit_cycle(double phase, std::vector<double>& y0, std::vector<double>& yd0) {
    const int samples = 512;
    const double h = kTwoPi * tau_ / samples;
    linear::StepMap s = linear::step_map(m_.alpha_z, m_.beta_z, tau_, h);
    std::vector<double> sh(n_), dsh(n_), sh1(n_), dsh1(n_), yy(n_, 0.0), zz(n_, 0.0);
    shape_at(phase, sh, dsh);
    for (int k = 0; k < samples; ++k) {
      shape_at(phase + static_cast<double>(k + 1) * (h / tau_), sh1, dsh1);
      for (std::size_t j = 0; j < n_; ++j) {
        double f0 = r_[j] * sh[j], df0 = r_[j] * dsh[j] / tau_;
        double f1 = r_[j] * sh1[j], df1 = r_[j] * dsh1[j] / tau_;
        double y = yy[j], z = zz[j];
        double out[2];
        for (int r = 0; r < 2; ++r)
          out[r] = s.m[r][linear::kY] * y + s.m[r][linear::kZ] * z +
                   s.m[r][linear::kUzP0] * f0 + s.m[r][linear::kUzM0] * df0 +
                   s.m[r][linear::kUzP1] * f1 + s.m[r][linear::kUzM1] * df1 +
                   s.m[r][linear::kGP0] * g_[j] + s.m[r][linear::kGP1] * g_[j];
        yy[j] = out[0];
        zz[j] = out[1];
      }
      sh.swap(sh1);
      dsh.swap(dsh1);
    }
    double p[2][2] = {{s.m[0][0], s.m[0][1]}, {s.m[1][0], s.m[1][1]}};
    for (int i = 0; i < 9; ++i) {  // Phi^512
      double q[2][2];
      for (int r = 0; r < 2; ++r)
        for (int c = 0; c < 2; ++c) q[r][c] = p[r][0] * p[0][c] + p[r][1] * p[1][c];
      for (int r = 0; r < 2; ++r)
        for (int c = 0; c < 2; ++c) p[r][c] = q[r][c];
    }
    double a = 1.0 - p[0][0], b = -p[0][1], c = -p[1][0], d = 1.0 - p[1][1];
    double det = a * d - b * c;
    y0.assign(n_, 0.0);
    yd0.assign(n_, 0.0);
    for (std::size_t j = 0; j < n_; ++j) {
      double y = (d * yy[j] - b * zz[j]) / det, z = (a * zz[j] - c * yy[j]) / det;
      y0[j] = y;
      yd0[j] = z / tau_;
    }
  }
};

}  // namespace dmpkit
