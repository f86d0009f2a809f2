// dmpkit C++ runner: the model files that dmpkit.data.modelfile.save_model writes.
//
// load_model(path) reads a file of format "dmpkit-model", schema 1 or 2, of one of the model
// types DiscreteDMP, RhythmicDMP, CartesianDMP and PeriodicCartesianDMP, and checks what the
// runners read: every required key is there, every value has its type, every array its shape
// (D, K and the pose sizes agree across the file) and only finite numbers. Keys of the learned
// section that this reader does not know are refused (a newer file may carry something that
// changes the replay); hyperparameters it does not use (the learner's options) are skipped.
#pragma once

#include <cmath>
#include <string>
#include <vector>

#include "json.hpp"

namespace dmpkit {

enum class Formulation { Schaal2003, Ijspeert2013, Hoffmann2009, MinJerk };

inline const char* formulation_name(Formulation f) {
  switch (f) {
    case Formulation::Schaal2003: return "schaal2003";
    case Formulation::Ijspeert2013: return "ijspeert2013";
    case Formulation::Hoffmann2009: return "hoffmann2009";
    default: return "minjerk";
  }
}

// A fitted discrete DMP (DiscreteDMP), or the inner six-DOF DMP of a CartesianDMP.
struct DiscreteModel {
  Formulation formulation = Formulation::MinJerk;
  double alpha_z = 0, beta_z = 0, alpha_phase = 0, alpha_goal = 0, convergence = 0;
  std::vector<double> centres, widths;  // K
  std::vector<double> weights;          // D x K, row-major
  std::vector<double> start, goal, start_velocity;  // D
  std::vector<double> transport;  // K (minjerk only)
  double duration = 0;
  std::size_t n_dof = 0, n_basis = 0;
  std::vector<std::string> dof_names;
};

// A fitted rhythmic DMP (RhythmicDMP), or the inner six-DOF DMP of a PeriodicCartesianDMP.
struct RhythmicModel {
  double alpha_z = 0, beta_z = 0;
  std::vector<double> centres, widths;  // K
  std::vector<double> weights;          // D x K, row-major
  std::vector<double> baseline, amplitude, frequency_ratios;  // D
  double period = 0;
  std::size_t n_dof = 0, n_basis = 0;
  std::vector<std::string> dof_names;
};

// A fitted discrete pose DMP (CartesianDMP): quaternions are (w, x, y, z).
struct CartesianModel {
  DiscreteModel dmp;  // six DOF: position and rotation vector
  bool similarity = false;  // scaling "similarity" (else "none")
  double start_position[3], goal_position[3], start_rotation[3];
  double start_orientation[4], goal_orientation[4];
};

// A fitted periodic pose DMP (PeriodicCartesianDMP).
struct PeriodicCartesianModel {
  RhythmicModel dmp;  // six DOF: position and rotation vector around the rest orientation
  double rest_orientation[4];
};

namespace detail {

class Reader {
 public:
  Reader(const std::string& file, const json::Value& root) : file_(file), root_(root) {}

  [[noreturn]] void fail(const std::string& what) const {
    throw FileFormatError(file_ + ": " + what);
  }

  const json::Value& section(const char* name) const {
    const json::Value* v = root_.find(name);
    if (!v) fail(std::string("missing key ") + name);
    if (!v->is_object()) fail(std::string(name) + " must be an object");
    return *v;
  }

  const json::Value* get(const json::Value& sec, const char* sname, const char* key,
                         bool required) const {
    const json::Value* v = sec.find(key);
    if (!v && required) fail(std::string("missing key ") + sname + "." + key);
    return v;
  }

  double number(const json::Value& sec, const char* sname, const char* key, bool positive,
                bool required = true, double fallback = 0.0) const {
    const json::Value* v = get(sec, sname, key, required);
    if (!v) return fallback;
    if (!v->is_number()) fail(std::string(sname) + "." + key + " must be a number");
    if (positive && !(v->number > 0.0)) fail(std::string(sname) + "." + key + " must be > 0");
    return v->number;
  }

  std::string text(const json::Value& sec, const char* sname, const char* key,
                   bool required = true, const char* fallback = "") const {
    const json::Value* v = get(sec, sname, key, required);
    if (!v) return fallback;
    if (!v->is_string()) fail(std::string(sname) + "." + key + " must be a string");
    return v->string;
  }

  // A vector of `n` finite numbers (n == 0: any length >= 1, returned; its length is then set).
  std::vector<double> vec(const json::Value& sec, const char* sname, const char* key,
                          std::size_t& n, const char* dim, bool required = true,
                          bool positive = false) const {
    const json::Value* v = get(sec, sname, key, required);
    if (!v) return {};
    std::string name = std::string(sname) + "." + key;
    if (!v->is_array()) fail(name + " must be an array");
    if (v->array.empty()) fail(name + " must not be empty");
    if (n == 0) n = v->array.size();
    if (v->array.size() != n)
      fail(name + " has length " + std::to_string(v->array.size()) + ": axis 0 (" + dim +
           ") should have length " + std::to_string(n) + " to match the other arrays");
    std::vector<double> out;
    out.reserve(n);
    for (const auto& x : v->array) {
      if (!x.is_number()) fail(name + " must hold numbers only");
      if (positive && !(x.number > 0.0)) fail(name + " must be > 0");
      out.push_back(x.number);
    }
    return out;
  }

  std::vector<double> matrix(const json::Value& sec, const char* sname, const char* key,
                             std::size_t& rows, std::size_t& cols) const {
    const json::Value* v = get(sec, sname, key, true);
    std::string name = std::string(sname) + "." + key;
    if (!v->is_array() || v->array.empty()) fail(name + " must be a non-empty array of arrays");
    if (rows == 0) rows = v->array.size();
    if (v->array.size() != rows)
      fail(name + " has " + std::to_string(v->array.size()) + " rows: axis 0 (D) should have length " +
           std::to_string(rows) + " to match the other arrays");
    std::vector<double> out;
    for (const auto& row : v->array) {
      if (!row.is_array()) fail(name + " must be an array of arrays");
      if (cols == 0) cols = row.array.size();
      if (row.array.size() != cols)
        fail(name + " has a row of length " + std::to_string(row.array.size()) +
             ": axis 1 (K) should have length " + std::to_string(cols) +
             " to match the other arrays");
      for (const auto& x : row.array) {
        if (!x.is_number()) fail(name + " must hold numbers only");
        out.push_back(x.number);
      }
    }
    return out;
  }

  void only_keys(const json::Value& sec, const char* sname,
                 const std::vector<std::string>& known) const {
    for (const auto& kv : sec.object) {
      bool ok = false;
      for (const auto& k : known) ok = ok || k == kv.first;
      if (!ok) fail(std::string("unknown key ") + sname + "." + kv.first);
    }
  }

  std::vector<std::string> names(std::size_t n) const {
    std::vector<std::string> out;
    const json::Value* v = root_.find("dof_names");
    if (v && v->is_array()) {
      if (v->array.size() != n) fail("dof_names must hold one name per DOF");
      for (const auto& x : v->array) {
        if (!x.is_string()) fail("dof_names must hold strings");
        out.push_back(x.string);
      }
      return out;
    }
    if (v && v->type != json::Value::Type::Null) fail("dof_names must be an array or null");
    for (std::size_t j = 0; j < n; ++j) out.push_back("y" + std::to_string(j));
    return out;
  }

 private:
  std::string file_;
  const json::Value& root_;
};

inline const std::vector<std::string>& discrete_learned_keys() {
  static const std::vector<std::string> keys = {"centres", "widths", "weights", "start", "goal",
                                                "start_velocity", "duration", "forcing_weight",
                                                "transport"};
  return keys;
}

inline const std::vector<std::string>& rhythmic_learned_keys() {
  static const std::vector<std::string> keys = {"centres", "widths", "weights", "period",
                                                "baseline", "amplitude", "frequency_ratios",
                                                "periodicity"};
  return keys;
}

inline DiscreteModel read_discrete(const Reader& r, const json::Value& h, const json::Value& l,
                                   std::size_t expect_dof) {
  DiscreteModel m;
  std::string form = r.text(h, "hyperparameters", "formulation");
  if (form == "schaal2003") m.formulation = Formulation::Schaal2003;
  else if (form == "ijspeert2013") m.formulation = Formulation::Ijspeert2013;
  else if (form == "hoffmann2009") m.formulation = Formulation::Hoffmann2009;
  else if (form == "minjerk") m.formulation = Formulation::MinJerk;
  else r.fail("hyperparameters.formulation must be one of 'schaal2003', 'ijspeert2013', "
              "'hoffmann2009', 'minjerk', got '" + form + "'");
  m.alpha_z = r.number(h, "hyperparameters", "alpha_z", true);
  m.beta_z = r.number(h, "hyperparameters", "beta_z", true);
  m.alpha_phase = r.number(h, "hyperparameters", "alpha_phase", true);
  m.alpha_goal = r.number(h, "hyperparameters", "alpha_goal", true);
  m.convergence = r.number(h, "hyperparameters", "convergence", true);
  if (!(m.convergence < 1.0)) r.fail("hyperparameters.convergence must be < 1");
  std::size_t k = 0, d = expect_dof;
  m.centres = r.vec(l, "learned", "centres", k, "K");
  m.widths = r.vec(l, "learned", "widths", k, "K", true, true);
  m.weights = r.matrix(l, "learned", "weights", d, k);
  m.start = r.vec(l, "learned", "start", d, "D");
  m.goal = r.vec(l, "learned", "goal", d, "D");
  m.start_velocity = r.vec(l, "learned", "start_velocity", d, "D");
  m.duration = r.number(l, "learned", "duration", true);
  std::size_t dd = d;
  r.vec(l, "learned", "forcing_weight", dd, "D", false);
  if (m.formulation == Formulation::MinJerk) {
    if (!l.find("transport"))
      r.fail("learned.transport is missing: files of the minjerk formulation written before "
             "dmpkit carried it lack it; load and save the model again with dmpkit");
    m.transport = r.vec(l, "learned", "transport", k, "K");
  } else if (l.find("transport")) {
    r.fail("learned.transport belongs to the minjerk formulation only");
  }
  m.n_dof = d;
  m.n_basis = k;
  return m;
}

inline RhythmicModel read_rhythmic(const Reader& r, const json::Value& h, const json::Value& l,
                                   std::size_t expect_dof) {
  RhythmicModel m;
  m.alpha_z = r.number(h, "hyperparameters", "alpha_z", true);
  m.beta_z = r.number(h, "hyperparameters", "beta_z", true);
  std::size_t k = 0, d = expect_dof;
  m.centres = r.vec(l, "learned", "centres", k, "K");
  m.widths = r.vec(l, "learned", "widths", k, "K", true, true);
  m.weights = r.matrix(l, "learned", "weights", d, k);
  m.period = r.number(l, "learned", "period", true);
  m.baseline = r.vec(l, "learned", "baseline", d, "D");
  m.amplitude = r.vec(l, "learned", "amplitude", d, "D", true, true);
  m.frequency_ratios = r.vec(l, "learned", "frequency_ratios", d, "D", true, true);
  for (double x : m.frequency_ratios)
    if (x != std::round(x)) r.fail("learned.frequency_ratios must be integers");
  r.number(l, "learned", "periodicity", false, false);
  m.n_dof = d;
  m.n_basis = k;
  return m;
}

inline void fixed(const Reader& r, const json::Value& l, const char* key, double* out,
                  std::size_t n) {
  std::size_t len = n;
  std::vector<double> v = r.vec(l, "learned", key, len, n == 3 ? "P" : "Q");
  for (std::size_t i = 0; i < n; ++i) out[i] = v[i];
}

// Check a unit quaternion (norm within 1e-6 of 1, as dmpkit's reader) and renormalise it.
inline void unit(const Reader& r, double* q, const char* key) {
  double n = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  if (!(std::fabs(n - 1.0) <= 1e-6))
    r.fail(std::string("learned.") + key + " must be a unit quaternion");
  for (int i = 0; i < 4; ++i) q[i] /= n;
}

}  // namespace detail

// What a model file holds: the model type and the model of that type.
struct ModelFile {
  std::string model_type;  // "DiscreteDMP", "RhythmicDMP", "CartesianDMP", "PeriodicCartesianDMP"
  DiscreteModel discrete;             // DiscreteDMP
  RhythmicModel rhythmic;             // RhythmicDMP
  CartesianModel cartesian;           // CartesianDMP
  PeriodicCartesianModel periodic;    // PeriodicCartesianDMP
};

// Read and check a model file written by dmpkit.data.modelfile.save_model.
inline ModelFile load_model(const std::string& path) {
  json::Value root = json::parse_file(path);
  detail::Reader r(path, root);
  if (!root.is_object()) r.fail("not a model file (the top level must be a JSON object)");
  const json::Value* format = root.find("format");
  if (!format || !format->is_string() || format->string != "dmpkit-model")
    r.fail("not a model file (no \"format\": \"dmpkit-model\")");
  const json::Value* schema = root.find("schema_version");
  if (!schema || !schema->is_number() || !schema->integer ||
      !(schema->number == 1.0 || schema->number == 2.0))
    r.fail("schema_version must be 1 or 2");
  r.only_keys(root, "(top level)", {"format", "schema_version", "model_type", "dmpkit_version",
                                    "dof_names", "hyperparameters", "learned"});
  const json::Value* type = root.find("model_type");
  if (!type || !type->is_string()) r.fail("missing key model_type");
  const json::Value& h = r.section("hyperparameters");
  const json::Value& l = r.section("learned");
  ModelFile out;
  out.model_type = type->string;
  if (type->string == "DiscreteDMP") {
    r.only_keys(l, "learned", detail::discrete_learned_keys());
    out.discrete = detail::read_discrete(r, h, l, 0);
    out.discrete.dof_names = r.names(out.discrete.n_dof);
  } else if (type->string == "RhythmicDMP") {
    r.only_keys(l, "learned", detail::rhythmic_learned_keys());
    out.rhythmic = detail::read_rhythmic(r, h, l, 0);
    out.rhythmic.dof_names = r.names(out.rhythmic.n_dof);
  } else if (type->string == "CartesianDMP") {
    std::vector<std::string> keys = detail::discrete_learned_keys();
    for (const char* k : {"start_position", "goal_position", "start_orientation",
                          "goal_orientation", "start_rotation"})
      keys.push_back(k);
    r.only_keys(l, "learned", keys);
    CartesianModel& c = out.cartesian;
    c.dmp = detail::read_discrete(r, h, l, 6);
    std::string scaling = r.text(h, "hyperparameters", "scaling", false, "none");
    if (scaling != "none" && scaling != "similarity")
      r.fail("hyperparameters.scaling must be 'none' or 'similarity', got '" + scaling + "'");
    c.similarity = scaling == "similarity";
    detail::fixed(r, l, "start_position", c.start_position, 3);
    detail::fixed(r, l, "goal_position", c.goal_position, 3);
    detail::fixed(r, l, "start_rotation", c.start_rotation, 3);
    detail::fixed(r, l, "start_orientation", c.start_orientation, 4);
    detail::fixed(r, l, "goal_orientation", c.goal_orientation, 4);
    detail::unit(r, c.start_orientation, "start_orientation");
    detail::unit(r, c.goal_orientation, "goal_orientation");
  } else if (type->string == "PeriodicCartesianDMP") {
    std::vector<std::string> keys = detail::rhythmic_learned_keys();
    keys.push_back("rest_orientation");
    r.only_keys(l, "learned", keys);
    out.periodic.dmp = detail::read_rhythmic(r, h, l, 6);
    detail::fixed(r, l, "rest_orientation", out.periodic.rest_orientation, 4);
    detail::unit(r, out.periodic.rest_orientation, "rest_orientation");
  } else {
    r.fail("unknown model_type '" + type->string +
           "' (this reader knows DiscreteDMP, RhythmicDMP, CartesianDMP, PeriodicCartesianDMP)");
  }
  return out;
}

}  // namespace dmpkit
