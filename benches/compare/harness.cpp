// Pinocchio's half of the side-by-side comparison (see run.sh).
//
//   pin_harness <urdf> <configs.csv> <model id> <label>
//
// Reads the configurations written by `rmp_compare configs` (q by joint name,
// base pose as a row-major 4x4), maps them onto Pinocchio's free-flyer
// configuration [xyz, quaternion xyzw, joints], prints CHECK lines at
// configuration 0 and times, with the same loop as rmp_benches::time_per_call:
//   fk        forwardKinematics(model, data, q)
//   ccrba     ccrba(model, data, q, 0)              (FK + Ag + Ig + com + hg)
//   cmm       computeCentroidalMap(model, data, q)  (FK + Ag)
//   com_jac   jacobianCenterOfMass(model, data, q)  (FK + subtree CoMs + Jcom)
//   ccrba_fd  the 9 x nv Jacobian of (Ig, m c) by central differences of
//             ccrba: 2 nv ccrba calls with q (+) +-h e_k (pinocchio::integrate)
//   crba      crba(model, data, q)                  (the upper triangle of M)
//   rnea      rnea(model, data, q, v, 0)            (the bias forces h(q, v))
// Output: RESULT pin<label> <model> <algo> <median ns> <min ns> <batches> <calls/batch>.
#include <pinocchio/algorithm/center-of-mass.hpp>
#include <pinocchio/algorithm/centroidal.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/multibody.hpp>
#include <pinocchio/parsers/urdf.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

using Clock = std::chrono::steady_clock;
namespace pin = pinocchio;

template <class T> static inline void escape(T const &value) { asm volatile("" : : "r"(&value) : "memory"); }

struct Timing {
  double median_ns, min_ns;
  size_t batches, calls_per_batch;
};

static double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// The loop of rmp_benches::time_per_call, with the same default budget.
template <class F> static Timing time_per_call(double measure_s, F &&f) {
  const double warm_up = 0.2, batch = 0.002;
  const size_t min_batches = 31;
  auto start = Clock::now();
  size_t calls = 0;
  while (seconds_since(start) < warm_up || calls < 8) f(calls++);
  double per_call = seconds_since(start) / double(calls);
  size_t n = std::max<size_t>(1, size_t(std::ceil(batch / per_call)));
  std::vector<double> samples;
  auto begin = Clock::now();
  size_t i = 0;
  while (seconds_since(begin) < measure_s || samples.size() < min_batches) {
    auto t = Clock::now();
    for (size_t k = 0; k < n; ++k) f(i++);
    samples.push_back(seconds_since(t) * 1e9 / double(n));
  }
  std::sort(samples.begin(), samples.end());
  size_t m = samples.size();
  double med = m % 2 ? samples[m / 2] : 0.5 * (samples[m / 2 - 1] + samples[m / 2]);
  return {med, samples[0], m, n};
}

static std::vector<std::string> split(const std::string &s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) out.push_back(item);
  return out;
}

// The 9-vector (Ixx, Ixy, Ixz, Iyy, Iyz, Izz, m cx, m cy, m cz) after ccrba.
static Eigen::Matrix<double, 9, 1> strung(const pin::Data &data) {
  const Eigen::Matrix3d I = data.Ig.inertia().matrix();
  const Eigen::Vector3d h = data.Ig.mass() * data.com[0];
  Eigen::Matrix<double, 9, 1> s;
  s << I(0, 0), I(0, 1), I(0, 2), I(1, 1), I(1, 2), I(2, 2), h.x(), h.y(), h.z();
  return s;
}

int main(int argc, char **argv) {
  if (argc != 5) {
    std::cerr << "usage: pin_harness <urdf> <configs.csv> <model id> <label>\n";
    return 2;
  }
  const std::string urdf = argv[1], csv = argv[2], id = argv[3], side = std::string("pin") + argv[4];
  double measure_s = 1.0;
  if (const char *ms = std::getenv("RMP_COMPARE_MEASURE_MS")) measure_s = std::atof(ms) / 1000.0;

  pin::Model model;
  pin::urdf::buildModel(urdf, pin::JointModelFreeFlyer(), model);
  pin::Data data(model);

  // Configurations: map columns by joint name.
  std::ifstream in(csv);
  if (!in) {
    std::cerr << "cannot read " << csv << "\n";
    return 1;
  }
  std::string line;
  std::getline(in, line);
  const std::vector<std::string> header = split(line);
  auto column = [&](const std::string &name) -> int {
    auto it = std::find(header.begin(), header.end(), name);
    return it == header.end() ? -1 : int(it - header.begin());
  };
  int tcol[12];
  for (int k = 0; k < 12; ++k) {
    tcol[k] = column("T" + std::to_string(k / 4) + std::to_string(k % 4));
    if (tcol[k] < 0) throw std::runtime_error("missing base column");
  }
  std::vector<std::pair<int, int>> joint_cols;  // (column, joint id)
  for (pin::JointIndex j = 2; j < (pin::JointIndex)model.njoints; ++j) {
    int c = column("q:" + model.names[j]);
    if (c < 0) {
      std::cerr << "joint " << model.names[j] << " is not in " << csv << "\n";
      return 1;
    }
    if (model.nqs[j] != 1 && model.nqs[j] != 2) {
      std::cerr << "joint " << model.names[j] << " has nq " << model.nqs[j] << "\n";
      return 1;
    }
    joint_cols.emplace_back(c, int(j));
  }
  if (int(joint_cols.size()) + 1 != model.njoints - 1) return 1;
  std::vector<Eigen::VectorXd> qs;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    std::vector<std::string> f = split(line);
    std::vector<double> v(f.size());
    for (size_t k = 0; k < f.size(); ++k) v[k] = std::strtod(f[k].c_str(), nullptr);
    Eigen::VectorXd q(model.nq);
    Eigen::Matrix3d R;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) R(r, c) = v[tcol[4 * r + c]];
    Eigen::Quaterniond quat(R);
    quat.normalize();
    q.head<3>() << v[tcol[3]], v[tcol[7]], v[tcol[11]];
    q.segment<4>(3) = quat.coeffs();  // x, y, z, w
    for (auto [c, j] : joint_cols) {
      int iq = model.idx_qs[j];
      if (model.nqs[j] == 1) {
        q[iq] = v[c];
      } else {  // continuous joint: (cos, sin)
        q[iq] = std::cos(v[c]);
        q[iq + 1] = std::sin(v[c]);
      }
    }
    qs.push_back(q);
  }
  if (qs.empty()) return 1;
  const size_t nc = qs.size();
  const Eigen::VectorXd v0 = Eigen::VectorXd::Zero(model.nv);
  // The timed velocity of rnea (the cost does not depend on its values).
  const Eigen::VectorXd v = Eigen::VectorXd::LinSpaced(model.nv, -1.0, 1.0);

  // FD of ccrba: the 9 x nv Jacobian of the strung-out centroidal inertia.
  const double h = 1e-6;
  Eigen::Matrix<double, 9, Eigen::Dynamic> fd(9, model.nv);
  Eigen::VectorXd dv = Eigen::VectorXd::Zero(model.nv), qp(model.nq), qm(model.nq);
  auto ccrba_fd = [&](const Eigen::VectorXd &q) {
    for (int k = 0; k < model.nv; ++k) {
      dv[k] = h;
      pin::integrate(model, q, dv, qp);
      dv[k] = -h;
      pin::integrate(model, q, dv, qm);
      dv[k] = 0.0;
      pin::ccrba(model, data, qp, v0);
      const Eigen::Matrix<double, 9, 1> sp = strung(data);
      pin::ccrba(model, data, qm, v0);
      fd.col(k) = (sp - strung(data)) / (2.0 * h);
    }
  };

  // Checks at configuration 0.
  pin::ccrba(model, data, qs[0], v0);
  const Eigen::Matrix3d Ig = data.Ig.inertia().matrix();
  std::printf("CHECK %s %s nv %d\n", side.c_str(), id.c_str(), model.nv);
  std::printf("CHECK %s %s mass %.12e\n", side.c_str(), id.c_str(), data.Ig.mass());
  std::printf("CHECK %s %s com %.12e %.12e %.12e\n", side.c_str(), id.c_str(), data.com[0].x(), data.com[0].y(), data.com[0].z());
  std::printf("CHECK %s %s Ig %.12e %.12e %.12e %.12e %.12e %.12e\n", side.c_str(), id.c_str(), Ig(0, 0), Ig(0, 1), Ig(0, 2), Ig(1, 1), Ig(1, 2), Ig(2, 2));
  ccrba_fd(qs[0]);
  std::printf("CHECK %s %s dIg_norm %.12e\n", side.c_str(), id.c_str(), fd.norm());
  pin::computeCentroidalMap(model, data, qs[0]);
  std::printf("CHECK %s %s Ag_norm %.12e\n", side.c_str(), id.c_str(), data.Ag.norm());
  pin::jacobianCenterOfMass(model, data, qs[0]);
  std::printf("CHECK %s %s Jcom_norm %.12e\n", side.c_str(), id.c_str(), data.Jcom.norm());
  // Norms are the same in both libraries' velocity orders (a permutation).
  pin::crba(model, data, qs[0]);
  data.M.triangularView<Eigen::StrictlyLower>() = data.M.transpose().triangularView<Eigen::StrictlyLower>();
  std::printf("CHECK %s %s M_norm %.12e\n", side.c_str(), id.c_str(), data.M.norm());
  // At rest the bias forces are gravity's (Pinocchio's default, -9.81 along z).
  pin::rnea(model, data, qs[0], v0, v0);
  std::printf("CHECK %s %s g_norm %.12e\n", side.c_str(), id.c_str(), data.tau.norm());
  std::fflush(stdout);

  // Profiling mode (for callgrind): PIN_PROFILE=<algo>:<iterations> runs one
  // algorithm in a loop and exits.
  if (const char *prof = std::getenv("PIN_PROFILE")) {
    std::string spec(prof);
    const std::string algo = spec.substr(0, spec.find(':'));
    const long iters = std::atol(spec.substr(spec.find(':') + 1).c_str());
    for (long i = 0; i < iters; ++i) {
      const Eigen::VectorXd &q = qs[size_t(i) % nc];
      if (algo == "fk") pin::forwardKinematics(model, data, q);
      else if (algo == "ccrba") pin::ccrba(model, data, q, v0);
      else if (algo == "cmm") pin::computeCentroidalMap(model, data, q);
      else if (algo == "com_jac") pin::jacobianCenterOfMass(model, data, q);
      else if (algo == "ccrba_fd") ccrba_fd(q);
      else if (algo == "crba") pin::crba(model, data, q);
      else if (algo == "rnea") pin::rnea(model, data, q, v, v0);
      else return 2;
      escape(data);
    }
    return 0;
  }

  auto report = [&](const char *algo, Timing t) {
    std::printf("RESULT %s %s %s %.3f %.3f %zu %zu\n", side.c_str(), id.c_str(), algo, t.median_ns, t.min_ns, t.batches, t.calls_per_batch);
    std::fflush(stdout);
  };
  report("fk", time_per_call(measure_s, [&](size_t i) {
    pin::forwardKinematics(model, data, qs[i % nc]);
    escape(data.oMi[1]);
  }));
  report("ccrba", time_per_call(measure_s, [&](size_t i) {
    pin::ccrba(model, data, qs[i % nc], v0);
    escape(data.Ig);
  }));
  report("cmm", time_per_call(measure_s, [&](size_t i) {
    pin::computeCentroidalMap(model, data, qs[i % nc]);
    escape(data.Ag);
  }));
  report("com_jac", time_per_call(measure_s, [&](size_t i) {
    pin::jacobianCenterOfMass(model, data, qs[i % nc]);
    escape(data.Jcom);
  }));
  report("ccrba_fd", time_per_call(measure_s, [&](size_t i) {
    ccrba_fd(qs[i % nc]);
    escape(fd);
  }));
  report("crba", time_per_call(measure_s, [&](size_t i) {
    pin::crba(model, data, qs[i % nc]);
    escape(data.M);
  }));
  report("rnea", time_per_call(measure_s, [&](size_t i) {
    pin::rnea(model, data, qs[i % nc], v, v0);
    escape(data.tau);
  }));
  return 0;
}
