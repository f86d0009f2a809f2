// dmpkit C++ runner: the exact discretisation of the linear systems that carry every DMP.
//
// As dmpkit.numerics.linear: each input of dx/dt = A x + B u is held over a step of length h as
// the cubic Hermite polynomial through its values and rates at both ends, and the step is
// integrated exactly by one matrix exponential of Van Loan's block generator [[A, B E], [0, N]]
// (scaling and squaring of the Taylor series, matrix products only). Everything here works on
// fixed-size arrays on the stack: a new step length inside a control tick costs one 14 x 14
// exponential (microseconds) and no heap allocation.
#pragma once

#include <array>
#include <cmath>
#include <cstddef>

namespace dmpkit {
namespace linear {

constexpr std::size_t kMax = 14;  // the transformation system's generator: 2 + 4 * 3

// A square matrix of runtime size n <= kMax, row-major, on the stack.
struct Mat {
  std::size_t n = 0;
  std::array<double, kMax * kMax> a{};
  double& operator()(std::size_t r, std::size_t c) { return a[r * kMax + c]; }
  double operator()(std::size_t r, std::size_t c) const { return a[r * kMax + c]; }
};

inline Mat identity(std::size_t n) {
  Mat m;
  m.n = n;
  for (std::size_t i = 0; i < n; ++i) m(i, i) = 1.0;
  return m;
}

inline Mat multiply(const Mat& x, const Mat& y) {
  Mat out;
  out.n = x.n;
  for (std::size_t r = 0; r < x.n; ++r)
    for (std::size_t c = 0; c < x.n; ++c) {
      double acc = 0.0;
      for (std::size_t k = 0; k < x.n; ++k) acc += x(r, k) * y(k, c);
      out(r, c) = acc;
    }
  return out;
}

// exp(M) by scaling and squaring of its Taylor series (Moler and Van Loan 2003, methods 1 and 3):
// M is halved until its infinity norm is at most 1/2, at most 20 terms are summed (the series
// stops once a term no longer changes the sum), and the result squared back.
inline Mat expm(const Mat& m) {
  const std::size_t n = m.n;
  double norm = 0.0;
  for (std::size_t r = 0; r < n; ++r) {
    double row = 0.0;
    for (std::size_t c = 0; c < n; ++c) row += std::fabs(m(r, c));
    norm = std::fmax(norm, row);
  }
  int squarings = norm > 0.5 ? static_cast<int>(std::ceil(std::log2(norm / 0.5))) : 0;
  Mat x = m;
  const double divisor = std::ldexp(1.0, squarings);
  for (std::size_t r = 0; r < n; ++r)
    for (std::size_t c = 0; c < n; ++c) x(r, c) = m(r, c) / divisor;
  Mat term = identity(n);
  Mat result = identity(n);
  for (int k = 1; k <= 20; ++k) {
    term = multiply(term, x);
    bool changes = false;
    for (std::size_t r = 0; r < n; ++r)
      for (std::size_t c = 0; c < n; ++c) {
        term(r, c) /= k;
        result(r, c) += term(r, c);
      }
    for (std::size_t r = 0; r < n && !changes; ++r)
      for (std::size_t c = 0; c < n; ++c)
        if (std::fabs(term(r, c)) > 1e-17 * std::fabs(result(r, c))) {
          changes = true;
          break;
        }
    if (!changes) break;
  }
  for (int i = 0; i < squarings; ++i) result = multiply(result, result);
  return result;
}

// The exact one-step propagators of dx/dt = A x + B u with n <= 2 states and m <= 3 cubic-
// Hermite inputs: x(h) = phi x(0) + gamma q, q[4j..4j+3] = (u_j(0), u_j'(0), u_j(h), u_j'(h)).
struct Propagators {
  double phi[2][2];
  double gamma[2][12];
};

inline Propagators hermite_step(std::size_t n, std::size_t m, const double a[2][2],
                                const double b[2][3], double h) {
  Mat g;
  g.n = n + 4 * m;
  for (std::size_t r = 0; r < n; ++r) {
    for (std::size_t c = 0; c < n; ++c) g(r, c) = a[r][c] * h;
    for (std::size_t j = 0; j < m; ++j) g(r, n + 4 * j) = b[r][j] * h;
  }
  for (std::size_t j = 0; j < m; ++j)
    for (std::size_t i = 0; i < 3; ++i) g(n + 4 * j + i, n + 4 * j + i + 1) = h;
  Mat e = expm(g);
  // Hermite data (p0, p0', p1, p1') to Taylor data (p, p', p'', p''') at the step's start.
  double inv = 1.0 / h, inv2 = inv * inv;
  double h2t[4][4] = {{1.0, 0.0, 0.0, 0.0},
                      {0.0, 1.0, 0.0, 0.0},
                      {-6.0 * inv2, -4.0 * inv, 6.0 * inv2, -2.0 * inv},
                      {12.0 * inv2 * inv, 6.0 * inv2, -12.0 * inv2 * inv, 6.0 * inv2}};
  Propagators p{};
  for (std::size_t r = 0; r < n; ++r) {
    for (std::size_t c = 0; c < n; ++c) p.phi[r][c] = e(r, c);
    for (std::size_t j = 0; j < m; ++j)
      for (std::size_t c = 0; c < 4; ++c) {
        double acc = 0.0;
        for (std::size_t k = 0; k < 4; ++k) acc += e(r, n + 4 * j + k) * h2t[k][c];
        p.gamma[r][4 * j + c] = acc;
      }
  }
  return p;
}

// Columns of the stacked vector of one DOF that a step map multiplies.
enum Column : std::size_t {
  kY = 0, kZ = 1,
  kUyP0 = 2, kUyM0 = 3, kUyP1 = 4, kUyM1 = 5,
  kUzP0 = 6, kUzM0 = 7, kUzP1 = 8, kUzM1 = 9,
  kGP0 = 10, kGM0 = 11, kGP1 = 12, kGM1 = 13,
};

// One step of the transformation system, tau dy/dt = z + u_y, tau dz/dt = alpha_z (beta_z (g - y)
// - z) + u_z, state update and outputs together: M (4 x 14) with
// M [y, z, u_y: p0 m0 p1 m1, u_z: p0 m0 p1 m1, g: p0 m0 p1 m1] = [y1, z1, yd1, ydd1].
struct StepMap {
  double m[4][14];
};

inline StepMap step_map(double alpha_z, double beta_z, double tau, double dt) {
  double k = alpha_z * beta_z;
  double a[2][2] = {{0.0, 1.0 / tau}, {-k / tau, -alpha_z / tau}};
  double b[2][3] = {{1.0 / tau, 0.0, 0.0}, {0.0, 1.0 / tau, k / tau}};
  Propagators p = hermite_step(2, 3, a, b, dt);
  StepMap s{};
  for (std::size_t r = 0; r < 2; ++r) {
    s.m[r][0] = p.phi[r][0];
    s.m[r][1] = p.phi[r][1];
    for (std::size_t c = 0; c < 12; ++c) s.m[r][2 + c] = p.gamma[r][c];
  }
  // yd = (z1 + u_y1) / tau, ydd = ((alpha_z (beta_z (g1 - y1) - z1) + u_z1) / tau + u_y1') / tau.
  for (std::size_t c = 0; c < 14; ++c) {
    double uy = c == kUyP1 ? 1.0 : 0.0, duy = c == kUyM1 ? 1.0 : 0.0;
    double uz = c == kUzP1 ? 1.0 : 0.0, g = c == kGP1 ? 1.0 : 0.0;
    double y1 = s.m[0][c], z1 = s.m[1][c];
    s.m[2][c] = (z1 + uy) / tau;
    double zd = (alpha_z * (beta_z * (g - y1) - z1) + uz) / tau;
    s.m[3][c] = (zd + duy) / tau;
  }
  return s;
}

}  // namespace linear
}  // namespace dmpkit
