// dmpkit C++ runner: pose DMPs (dmpkit.primitives.cartesian_runner and cartesian_periodic).
//
// The orientation is carried, as in Ude et al. (2014) in the formulation of Koutras and
// Doulgeri (2020), by the rotation vector r of q = Exp(r) q_ref relative to a fixed reference:
// (p, r) are six DOF of one discrete (or rhythmic) DMP, and the orientation Exp(r) q_ref is
// computed at every step, never integrated. The world-frame angular velocity and acceleration
// are omega = J_l(r) dr/dt and alpha = J_l(r) d2r/dt2 + dJ_l/dt dr/dt. Quaternions are (w, x, y, z).
//
// Real time: as the inner runners; step() allocates nothing.
#pragma once

#include <cmath>
#include <stdexcept>
#include <vector>

#include "discrete.hpp"
#include "rhythmic.hpp"

namespace dmpkit {

namespace quat {

inline void product(const double* p, const double* q, double* out) {
  double pw = p[0], px = p[1], py = p[2], pz = p[3];
  double qw = q[0], qx = q[1], qy = q[2], qz = q[3];
  out[0] = pw * qw - px * qx - py * qy - pz * qz;
  out[1] = pw * qx + px * qw + py * qz - pz * qy;
  out[2] = pw * qy - px * qz + py * qw + pz * qx;
  out[3] = pw * qz + px * qy - py * qx + pz * qw;
}

// Exp(r) = (cos(|r|/2), sin(|r|/2) r / |r|).
inline void exp(const double* r, double* q) {
  double half = 0.5 * std::sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]);
  double s = half == 0.0 ? 0.5 : 0.5 * (std::sin(half) / half);
  q[0] = std::cos(half);
  q[1] = s * r[0];
  q[2] = s * r[1];
  q[3] = s * r[2];
}

// The rotation vector with angle in [0, pi] of the rotation q (q and -q alike).
inline void principal_log(const double* q_in, double* r) {
  double sign = q_in[0] < 0.0 ? -1.0 : 1.0;
  double w = sign * q_in[0], v[3] = {sign * q_in[1], sign * q_in[2], sign * q_in[3]};
  double m = std::fmax(std::fabs(v[0]), std::fmax(std::fabs(v[1]), std::fabs(v[2])));
  double safe = m > 0.0 ? m : 1.0;
  double sc[3] = {v[0] / safe, v[1] / safe, v[2] / safe};
  double n = std::sqrt(sc[0] * sc[0] + sc[1] * sc[1] + sc[2] * sc[2]);
  double s = m * n;
  double angle = 2.0 * std::atan2(s, w);
  if (s < 1e-12 && w > 0.0) {
    for (int i = 0; i < 3; ++i) r[i] = (2.0 / w) * v[i];
    return;
  }
  double nn = n > 0.0 ? n : 1.0;
  for (int i = 0; i < 3; ++i) r[i] = angle * (sc[i] / nn);
}

// The rotation vector of the same rotation as r nearest to `reference`.
inline void nearest_branch(const double* r, const double* reference, double* out) {
  double angle = std::sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]);
  double ref_norm = std::sqrt(reference[0] * reference[0] + reference[1] * reference[1] +
                              reference[2] * reference[2]);
  bool tiny = angle < 1e-12;
  double axis[3];
  for (int i = 0; i < 3; ++i)
    axis[i] = tiny ? reference[i] / (ref_norm > 0.0 ? ref_norm : 1.0) : r[i] / angle;
  double along = axis[0] * reference[0] + axis[1] * reference[1] + axis[2] * reference[2];
  double k = std::nearbyint((along - angle) / kTwoPi);
  for (int i = 0; i < 3; ++i) out[i] = (angle + kTwoPi * k) * axis[i];
}

// a = (1 - cos t) / t^2, b = (t - sin t) / t^3 and a' / t, b' / t (Taylor series below 0.1).
inline void coefficients(double t, double& a, double& b, double& da, double& db) {
  double t2 = t * t;
  if (t < 0.1) {
    double t4 = t2 * t2;
    a = 0.5 - t2 / 24.0 + t4 / 720.0 - t4 * t2 / 40320.0 + t4 * t4 / 3628800.0;
    b = 1.0 / 6.0 - t2 / 120.0 + t4 / 5040.0 - t4 * t2 / 362880.0 + t4 * t4 / 39916800.0;
    da = -1.0 / 12.0 + t2 / 180.0 - t4 / 6720.0 + t4 * t2 / 453600.0;
    db = -1.0 / 60.0 + t2 / 1260.0 - t4 / 60480.0 + t4 * t2 / 4989600.0;
    return;
  }
  double h = std::sin(0.5 * t);
  double one_minus_cos = 2.0 * h * h, s = std::sin(t);
  a = one_minus_cos / t2;
  b = (t - s) / (t2 * t);
  da = (t * s - 2.0 * one_minus_cos) / (t2 * t2);
  db = (one_minus_cos * t - 3.0 * (t - s)) / (t2 * t2 * t);
}

// omega = J_l(r) rd and alpha = J_l(r) rdd + (dJ_l/dt) rd.
inline void rates(const double* r, const double* rd, const double* rdd, double* omega,
                  double* alpha) {
  double x = r[0], y = r[1], z = r[2], u = rd[0], v = rd[1], w = rd[2];
  double a, b, da, db;
  coefficients(std::sqrt(x * x + y * y + z * z), a, b, da, db);
  double c1x = y * w - z * v, c1y = z * u - x * w, c1z = x * v - y * u;
  double c2x = y * c1z - z * c1y, c2y = z * c1x - x * c1z, c2z = x * c1y - y * c1x;
  omega[0] = u + a * c1x + b * c2x;
  omega[1] = v + a * c1y + b * c2y;
  omega[2] = w + a * c1z + b * c2z;
  double p = rdd[0], q = rdd[1], s = rdd[2];
  double e1x = y * s - z * q, e1y = z * p - x * s, e1z = x * q - y * p;
  double e2x = y * e1z - z * e1y, e2y = z * e1x - x * e1z, e2z = x * e1y - y * e1x;
  double f1x = v * c1z - w * c1y, f1y = w * c1x - u * c1z, f1z = u * c1y - v * c1x;
  double dot = x * u + y * v + z * w;
  alpha[0] = p + a * e1x + b * e2x + da * dot * c1x + db * dot * c2x + b * f1x;
  alpha[1] = q + a * e1y + b * e2y + da * dot * c1y + db * dot * c2y + b * f1y;
  alpha[2] = s + a * e1z + b * e2z + da * dot * c1z + db * dot * c2z + b * f1z;
}

// J_l(r) = I + a [r]x + b [r]x^2.
inline void left_jacobian(const double* r, double j[3][3]) {
  double a, b, da, db;
  coefficients(std::sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]), a, b, da, db);
  double k[3][3] = {{0.0, -r[2], r[1]}, {r[2], 0.0, -r[0]}, {-r[1], r[0], 0.0}};
  for (int i = 0; i < 3; ++i)
    for (int c = 0; c < 3; ++c) {
      double kk = 0.0;
      for (int m = 0; m < 3; ++m) kk += k[i][m] * k[m][c];
      j[i][c] = (i == c ? 1.0 : 0.0) + a * k[i][c] + b * kk;
    }
}

}  // namespace quat

namespace detail {

// x = M^{-1} b for a 3 x 3 M (Cramer's rule on the adjugate); false when singular.
inline bool solve3(const double m[3][3], const double* b, double* x) {
  double inv[3][3];
  inv[0][0] = m[1][1] * m[2][2] - m[1][2] * m[2][1];
  inv[0][1] = m[0][2] * m[2][1] - m[0][1] * m[2][2];
  inv[0][2] = m[0][1] * m[1][2] - m[0][2] * m[1][1];
  inv[1][0] = m[1][2] * m[2][0] - m[1][0] * m[2][2];
  inv[1][1] = m[0][0] * m[2][2] - m[0][2] * m[2][0];
  inv[1][2] = m[0][2] * m[1][0] - m[0][0] * m[1][2];
  inv[2][0] = m[1][0] * m[2][1] - m[1][1] * m[2][0];
  inv[2][1] = m[0][1] * m[2][0] - m[0][0] * m[2][1];
  inv[2][2] = m[0][0] * m[1][1] - m[0][1] * m[1][0];
  double det = m[0][0] * inv[0][0] + m[0][1] * inv[1][0] + m[0][2] * inv[2][0];
  if (det == 0.0 || !std::isfinite(det)) return false;
  for (int i = 0; i < 3; ++i) x[i] = (inv[i][0] * b[0] + inv[i][1] * b[1] + inv[i][2] * b[2]) / det;
  return true;
}

// S = (|b| / |a|) R with S a = b, R the smallest rotation taking a's direction to b's.
inline void similarity(const double* a, const double* b, double s[3][3]) {
  double na = std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
  double nb = std::sqrt(b[0] * b[0] + b[1] * b[1] + b[2] * b[2]);
  for (int i = 0; i < 3; ++i)
    for (int c = 0; c < 3; ++c) s[i][c] = i == c ? 1.0 : 0.0;
  if (na < 1e-9 || nb < 1e-9) return;
  double ua[3] = {a[0] / na, a[1] / na, a[2] / na}, ub[3] = {b[0] / nb, b[1] / nb, b[2] / nb};
  double k[3] = {ua[1] * ub[2] - ua[2] * ub[1], ua[2] * ub[0] - ua[0] * ub[2],
                 ua[0] * ub[1] - ua[1] * ub[0]};
  double c = ua[0] * ub[0] + ua[1] * ub[1] + ua[2] * ub[2];
  double sk = std::sqrt(k[0] * k[0] + k[1] * k[1] + k[2] * k[2]);
  double rot[3][3];
  if (sk < 1e-12 && c < 0.0) {
    int smallest = 0;
    for (int i = 1; i < 3; ++i)
      if (std::fabs(ua[i]) < std::fabs(ua[smallest])) smallest = i;
    double e[3] = {0, 0, 0};
    e[smallest] = 1.0;
    double nrm[3] = {ua[1] * e[2] - ua[2] * e[1], ua[2] * e[0] - ua[0] * e[2],
                     ua[0] * e[1] - ua[1] * e[0]};
    double nn = std::sqrt(nrm[0] * nrm[0] + nrm[1] * nrm[1] + nrm[2] * nrm[2]);
    for (double& x : nrm) x /= nn;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) rot[i][j] = 2.0 * nrm[i] * nrm[j] - (i == j ? 1.0 : 0.0);
  } else {
    double kx[3][3] = {{0.0, -k[2], k[1]}, {k[2], 0.0, -k[0]}, {-k[1], k[0], 0.0}};
    double f = sk > 0.0 ? (1.0 - c) / (sk * sk) : 0.5;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) {
        double kk = 0.0;
        for (int m = 0; m < 3; ++m) kk += kx[i][m] * kx[m][j];
        rot[i][j] = (i == j ? 1.0 : 0.0) + kx[i][j] + kk * f;
      }
  }
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) s[i][j] = (nb / na) * rot[i][j];
}

}  // namespace detail

// The desired pose and its world-frame rates.
struct CartesianState {
  double position[3], orientation[4], velocity[3], angular_velocity[3], acceleration[3],
      angular_acceleration[3];
};

struct CartesianOptions {
  std::vector<double> start_position, goal_position;        // 3, default the demonstration's
  std::vector<double> start_orientation, goal_orientation;  // 4 (w, x, y, z)
  double duration = 0.0;        // s, default the demonstration's
  bool filter_changes = false;  // goal filter on set_goal (scaling "none" only)
};

// A discrete pose movement of a CartesianDMP in progress (start velocity: the demonstration's).
class CartesianRunner {
 public:
  explicit CartesianRunner(const CartesianModel& model, const CartesianOptions& options = {})
      : model_(model), runner_(init(model, options)) {
    state_of();
  }

  const CartesianState& state() const { return state_; }
  const DiscreteRunner& inner() const { return runner_; }
  double t() const { return runner_.t(); }
  double tau() const { return runner_.tau(); }
  double duration() const { return runner_.duration(); }
  void set_duration(double duration) { runner_.set_duration(duration); }

  // Move the goal pose (either may be null); the new orientation is reached by the rotation
  // vector nearest the current one. Scaling "none" only (with "similarity" the map is made anew
  // for the new goal, which this runner does not do).
  void set_goal(const double* position, const double* orientation) {
    if (similarity_)
      throw std::logic_error("set_goal: not supported for scaling 'similarity' in the C++ runner");
    double target[6];
    for (int i = 0; i < 6; ++i) target[i] = runner_.goal_target()[i];
    if (position)
      for (int i = 0; i < 3; ++i) target[i] = position[i];
    if (orientation) chart(orientation, y_ + 3, target + 3);
    runner_.set_goal(target);
  }

  // Advance by dt; coupling (6, may be null): world-frame linear and angular coupling added to
  // tau^2 times the acceleration and angular acceleration, held over the step.
  const CartesianState& step(double dt, const double* coupling = nullptr,
                             double phase_coupling = 0.0) {
    DiscreteStepTerms terms;
    terms.phase_coupling = phase_coupling;
    if (coupling) {
      double total[6];
      for (int i = 0; i < 6; ++i) total[i] = coupling[i];
      if (total[3] != 0.0 || total[4] != 0.0 || total[5] != 0.0) {
        double j[3][3];
        quat::left_jacobian(y_ + 3, j);
        if (!detail::solve3(j, coupling + 3, total + 3))
          throw std::invalid_argument("coupling: the rotation vector's Jacobian is singular");
      }
      if (similarity_) {
        for (int b = 0; b < 2; ++b) {
          double in[3] = {total[3 * b], total[3 * b + 1], total[3 * b + 2]};
          for (int i = 0; i < 3; ++i)
            total[3 * b + i] = inv_[b][i][0] * in[0] + inv_[b][i][1] * in[1] + inv_[b][i][2] * in[2];
        }
      }
      for (int i = 0; i < 6; ++i) coupling_[i] = total[i];
      terms.coupling = coupling_;
    }
    runner_.step(dt, terms);
    state_of();
    return state_;
  }

 private:
  CartesianModel model_;
  bool similarity_ = false;
  double goal_[6], anchor_[6], scale_[2][3][3], inv_[2][3][3], reference_[4];
  double y_[6], yd_[6], ydd_[6], coupling_[6];
  DiscreteRunner runner_;
  CartesianState state_{};

  static void fill(const std::vector<double>& given, const double* fallback, std::size_t n,
                   const char* name, double* out) {
    if (!given.empty() && given.size() != n)
      throw std::invalid_argument(std::string(name) + " must have " + std::to_string(n) +
                                  " entries");
    for (std::size_t i = 0; i < n; ++i) out[i] = given.empty() ? fallback[i] : given[i];
  }

  void chart(const double* orientation, const double* near, double* r) const {
    double n = std::sqrt(orientation[0] * orientation[0] + orientation[1] * orientation[1] +
                         orientation[2] * orientation[2] + orientation[3] * orientation[3]);
    if (!(std::fabs(n - 1.0) <= 1e-6))
      throw std::invalid_argument("orientation must be a unit quaternion");
    double q[4] = {orientation[0] / n, orientation[1] / n, orientation[2] / n, orientation[3] / n};
    double conj[4] = {reference_[0], -reference_[1], -reference_[2], -reference_[3]};
    double rel[4], log[3];
    quat::product(q, conj, rel);
    quat::principal_log(rel, log);
    quat::nearest_branch(log, near, r);
  }

  DiscreteRunner init(const CartesianModel& m, const CartesianOptions& o) {
    double p0[3], pg[3], q0[4], g[4];
    fill(o.start_position, m.start_position, 3, "start_position", p0);
    fill(o.goal_position, m.goal_position, 3, "goal_position", pg);
    fill(o.start_orientation, m.start_orientation, 4, "start_orientation", q0);
    fill(o.goal_orientation, m.goal_orientation, 4, "goal_orientation", g);
    for (double* q : {q0, g}) {
      double n = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
      if (!(std::fabs(n - 1.0) <= 1e-6))
        throw std::invalid_argument("orientations must be unit quaternions");
      for (int i = 0; i < 4; ++i) q[i] /= n;
    }
    similarity_ = m.similarity;
    if (o.filter_changes && similarity_)
      throw std::invalid_argument("filter_changes needs scaling 'none'");
    double conj[4] = {g[0], -g[1], -g[2], -g[3]}, rel[4], log[3], r0[3];
    quat::product(q0, conj, rel);
    quat::principal_log(rel, log);
    quat::nearest_branch(log, m.start_rotation, r0);
    double e[4], back[4];
    quat::exp(r0, e);
    quat::product(e, g, back);
    double dot = back[0] * q0[0] + back[1] * q0[1] + back[2] * q0[2] + back[3] * q0[3];
    for (int i = 0; i < 4; ++i) reference_[i] = dot >= 0.0 ? g[i] : -g[i];
    double y0[6] = {p0[0], p0[1], p0[2], r0[0], r0[1], r0[2]};
    double goal[6] = {pg[0], pg[1], pg[2], 0.0, 0.0, 0.0};
    for (int b = 0; b < 2; ++b)
      for (int i = 0; i < 3; ++i)
        for (int c = 0; c < 3; ++c) scale_[b][i][c] = inv_[b][i][c] = i == c ? 1.0 : 0.0;
    for (int i = 0; i < 6; ++i) goal_[i] = anchor_[i] = goal[i];
    std::vector<double> x0(y0, y0 + 6);
    if (similarity_) {
      double demo_start[6], demo_goal[6] = {m.goal_position[0], m.goal_position[1],
                                            m.goal_position[2], 0.0, 0.0, 0.0};
      for (int i = 0; i < 3; ++i) {
        demo_start[i] = m.start_position[i];
        demo_start[3 + i] = m.start_rotation[i];
      }
      for (int b = 0; b < 2; ++b) {
        double da[3], db[3];
        for (int i = 0; i < 3; ++i) {
          da[i] = demo_goal[3 * b + i] - demo_start[3 * b + i];
          db[i] = goal[3 * b + i] - y0[3 * b + i];
        }
        detail::similarity(da, db, scale_[b]);
        for (int c = 0; c < 3; ++c) {
          double unit[3] = {0, 0, 0}, col[3];
          unit[c] = 1.0;
          if (!detail::solve3(scale_[b], unit, col))
            throw std::invalid_argument("the similarity map is singular");
          for (int i = 0; i < 3; ++i) inv_[b][i][c] = col[i];
        }
      }
      for (int i = 0; i < 6; ++i) anchor_[i] = demo_goal[i];
      for (int b = 0; b < 2; ++b)
        for (int i = 0; i < 3; ++i) {
          double acc = 0.0;
          for (int c = 0; c < 3; ++c) acc += inv_[b][i][c] * (y0[3 * b + c] - goal_[3 * b + c]);
          x0[3 * b + i] = anchor_[3 * b + i] + acc;
        }
    }
    DiscreteOptions d;
    d.start = x0;
    d.goal.assign(anchor_, anchor_ + 6);
    d.duration = o.duration;
    d.filter_changes = o.filter_changes;
    return DiscreteRunner(m.dmp, d);
  }

  void state_of() {
    const auto &x = runner_.y(), &xd = runner_.yd(), &xdd = runner_.ydd();
    for (int b = 0; b < 2; ++b)
      for (int i = 0; i < 3; ++i) {
        int k = 3 * b + i;
        if (!similarity_) {
          y_[k] = x[k];
          yd_[k] = xd[k];
          ydd_[k] = xdd[k];
          continue;
        }
        double p = 0.0, v = 0.0, a = 0.0;
        for (int c = 0; c < 3; ++c) {
          p += (x[3 * b + c] - anchor_[3 * b + c]) * scale_[b][i][c];
          v += xd[3 * b + c] * scale_[b][i][c];
          a += xdd[3 * b + c] * scale_[b][i][c];
        }
        y_[k] = goal_[k] + p;
        yd_[k] = v;
        ydd_[k] = a;
      }
    quat::rates(y_ + 3, yd_ + 3, ydd_ + 3, state_.angular_velocity, state_.angular_acceleration);
    double e[4];
    quat::exp(y_ + 3, e);
    quat::product(e, reference_, state_.orientation);
    for (int i = 0; i < 3; ++i) {
      state_.position[i] = y_[i];
      state_.velocity[i] = yd_[i];
      state_.acceleration[i] = ydd_[i];
    }
  }
};

struct PeriodicCartesianOptions {
  double period = 0.0;     // s, default the demonstration's
  double amplitude = 1.0;  // factor on the demonstration's amplitudes
  double phase = 0.0;      // initial phase (rad)
  std::vector<double> rest_position;     // 3, default the demonstration's
  std::vector<double> rest_orientation;  // 4, default the demonstration's
};

// An oscillating pose of a PeriodicCartesianDMP around a fixed rest pose.
class PeriodicCartesianRunner {
 public:
  explicit PeriodicCartesianRunner(const PeriodicCartesianModel& model,
                                   const PeriodicCartesianOptions& options = {})
      : runner_(model.dmp, rhythmic_options(model, options)) {
    for (int i = 0; i < 3; ++i) {
      baseline_[i] = model.dmp.baseline[i];
      rest_position_[i] = options.rest_position.empty() ? baseline_[i] : options.rest_position.at(i);
    }
    if (!options.rest_position.empty() && options.rest_position.size() != 3)
      throw std::invalid_argument("rest_position must have 3 entries");
    if (!options.rest_orientation.empty()) {
      if (options.rest_orientation.size() != 4)
        throw std::invalid_argument("rest_orientation must have 4 entries");
      const auto& q = options.rest_orientation;
      double n = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
      if (!(std::fabs(n - 1.0) <= 1e-6))
        throw std::invalid_argument("rest_orientation must be a unit quaternion");
      for (int i = 0; i < 4; ++i) rest_orientation_[i] = q[i] / n;
    } else {
      for (int i = 0; i < 4; ++i) rest_orientation_[i] = model.rest_orientation[i];
    }
    double yd[6], zero[6] = {0, 0, 0, 0, 0, 0};
    for (int i = 0; i < 6; ++i) yd[i] = runner_.z()[i] / runner_.tau();
    combine(runner_.y().data(), yd, zero);
  }

  const CartesianState& state() const { return state_; }
  RhythmicRunner& inner() { return runner_; }
  const RhythmicRunner& inner() const { return runner_; }
  double t() const { return runner_.t(); }
  double phase() const { return runner_.phase(); }

  // Advance by dt; coupling (6, may be null) is added to tau dz/dt of (p, r).
  const CartesianState& step(double dt, const double* coupling = nullptr) {
    runner_.step(dt, coupling);
    combine(runner_.y().data(), runner_.yd().data(), runner_.ydd().data());
    return state_;
  }

 private:
  RhythmicRunner runner_;
  double baseline_[3], rest_position_[3], rest_orientation_[4];
  CartesianState state_{};

  static RhythmicOptions rhythmic_options(const PeriodicCartesianModel& m,
                                          const PeriodicCartesianOptions& o) {
    if (!(o.amplitude > 0.0 && std::isfinite(o.amplitude)))
      throw std::invalid_argument("amplitude must be > 0 and finite");
    RhythmicOptions r;
    r.period = o.period;
    r.phase = o.phase;
    r.amplitude = m.dmp.amplitude;
    for (double& a : r.amplitude) a *= o.amplitude;
    return r;
  }

  void combine(const double* y, const double* yd, const double* ydd) {
    quat::rates(y + 3, yd + 3, ydd + 3, state_.angular_velocity, state_.angular_acceleration);
    double e[4];
    quat::exp(y + 3, e);
    quat::product(e, rest_orientation_, state_.orientation);
    for (int i = 0; i < 3; ++i) {
      state_.position[i] = rest_position_[i] + y[i] - baseline_[i];
      state_.velocity[i] = yd[i];
      state_.acceleration[i] = ydd[i];
    }
  }
};

}  // namespace dmpkit
