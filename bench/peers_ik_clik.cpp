// Pinocchio's closed-loop IK in C++ on the Davies solver's 7-row task (bench_ik.py, issue 13):
// per waypoint, Newton steps on the torch-tip pose error (log6, local frame) and the rail row
// until the position and orientation errors are <= tol, each step a frame Jacobian and a 7x7
// LU solve. The same loop as peers_ik.pinocchio_clik, without Python around it.
//
// Usage: peers_ik_clik DIR, with DIR/model.bin (pin.Model.saveToBinary), DIR/poses.f64 (N x 4 x 4, row-major),
// DIR/rail.f64 (N), DIR/start.f64 (7), DIR/settings.f64 (tol, max_iter, repeats); solves the
// path `repeats` times from the start and writes the fastest repeat's DIR/ns.i64 (N),
// DIR/iterations.i64 (N), DIR/q.f64 (N x 7).
// Built by peers_ik.py against the pin wheel's headers and libraries (bench-only).

#include <chrono>
#include <cstdint>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/multibody.hpp>
#include <pinocchio/serialization.hpp>
#include <pinocchio/spatial.hpp>

template <typename T>
static std::vector<T> read_array(const std::string& path) {
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) throw std::runtime_error("cannot read " + path);
  const std::streamsize bytes = in.tellg();
  in.seekg(0);
  std::vector<T> out(static_cast<size_t>(bytes) / sizeof(T));
  in.read(reinterpret_cast<char*>(out.data()), bytes);
  return out;
}

template <typename T>
static void write_array(const std::string& path, const std::vector<T>& v) {
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(v.data()), static_cast<std::streamsize>(v.size() * sizeof(T)));
}

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: peers_ik_clik DIR\n";
    return 2;
  }
  const std::string dir = argv[1];
  pinocchio::Model model;
  model.loadFromBinary(dir + "/model.bin");   // Python's pin.Model.saveToBinary of the URDF
  pinocchio::Data data(model);
  const auto tip = model.getFrameId("torch_tip");
  const auto poses = read_array<double>(dir + "/poses.f64");
  const auto rail = read_array<double>(dir + "/rail.f64");
  const auto start = read_array<double>(dir + "/start.f64");
  const auto settings = read_array<double>(dir + "/settings.f64");
  const double tol = settings.at(0);
  const int max_iter = static_cast<int>(settings.at(1));
  const size_t n = rail.size();
  if (model.nq != 7 || model.nv != 7 || start.size() != 7 || poses.size() != 16 * n) {
    std::cerr << "expected a 7-joint model, 7 start joints and N poses\n";
    return 2;
  }
  std::vector<pinocchio::SE3> targets;
  targets.reserve(n);
  for (size_t i = 0; i < n; ++i) {
    Eigen::Map<const Eigen::Matrix<double, 4, 4, Eigen::RowMajor>> T(&poses[16 * i]);
    targets.emplace_back(T.topLeftCorner<3, 3>(), T.topRightCorner<3, 1>());
  }
  const int repeats = settings.size() > 2 ? static_cast<int>(settings[2]) : 1;
  Eigen::VectorXd q(7);
  Eigen::Matrix<double, 6, Eigen::Dynamic> J6 = Eigen::Matrix<double, 6, Eigen::Dynamic>::Zero(6, 7);
  Eigen::Matrix<double, 7, 7> J7 = Eigen::Matrix<double, 7, 7>::Zero();
  J7(6, 0) = 1.0;
  Eigen::Matrix<double, 7, 1> err;
  std::vector<int64_t> ns(n), its(n), run_ns(n);
  std::vector<double> qs(7 * n);
  int64_t best = -1;
  for (int rep = 0; rep < repeats; ++rep) {
    q = Eigen::Map<const Eigen::VectorXd>(start.data(), 7);
    int64_t total = 0;
    for (size_t i = 0; i < n; ++i) {
      const auto t0 = std::chrono::steady_clock::now();
      int it = 0;
      for (; it <= max_iter; ++it) {
        pinocchio::framesForwardKinematics(model, data, q);
        err.head<6>() = pinocchio::log6(targets[i].actInv(data.oMf[tip])).toVector();
        err[6] = q[0] - rail[i];
        if (std::max(err.head<3>().norm(), err.segment<3>(3).norm()) <= tol &&
            std::abs(err[6]) <= tol)
          break;
        J6.setZero();
        pinocchio::computeFrameJacobian(model, data, q, tip, pinocchio::LOCAL, J6);
        J7.topRows<6>() = J6;
        q -= J7.partialPivLu().solve(err);
      }
      const auto t1 = std::chrono::steady_clock::now();
      run_ns[i] = std::chrono::duration_cast<std::chrono::nanoseconds>(t1 - t0).count();
      total += run_ns[i];
      its[i] = it;
      for (int k = 0; k < 7; ++k) qs[7 * i + k] = q[k];
    }
    if (best < 0 || total < best) {
      best = total;
      ns = run_ns;
    }
  }
  write_array(dir + "/ns.i64", ns);
  write_array(dir + "/iterations.i64", its);
  write_array(dir + "/q.f64", qs);
  return 0;
}
