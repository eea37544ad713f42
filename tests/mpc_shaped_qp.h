// Random but realistic QPs with the exact shape of paper B's MPC, for the
// QP solvers' tests. For m moved joints and horizon N:
//   x = [q; qd; tau_prev] (3m), u = [dtau; v] (3m), v = a "virtual state"
//   that only enters the cost: W1 ||[q; qd] - v||^2 + W2 ||v - xi_d||^2,
//   with [q; qd]' = A_xi [q; qd] + B_xi (tau_prev + dtau) + w and
//   tau_prev' = tau_prev + dtau (dt = 1 ms).
// Bounds: |dtau| <= 1 Nm, a box on v, |tau_prev + dtau| <= 50 Nm and p = 2
// one-sided end-effector rows C_p q <= h. The reference q_d is a sine, so
// bounds become active. Deterministic for a given seed (std::mt19937_64).
#pragma once

#include <Eigen/Dense>
#include <cstdint>

#include "qp/ocp_qp.h"

namespace ortholab {

class MpcShapedQpGenerator {
 public:
  // Throws std::invalid_argument unless m >= 1 and N >= 1.
  MpcShapedQpGenerator(int m, int N, uint64_t seed);

  // The MPC problem at closed-loop step `step` (the reference moved by
  // `step` stages) from the measured state x0 (3m).
  OcpQp Make(int step, const Eigen::VectorXd& x0) const;
  // The state the sequence starts from.
  const Eigen::VectorXd& initial_state() const { return x_init_; }
  // One step of the (exact) plant: A x + B u + w.
  Eigen::VectorXd Step(const Eigen::VectorXd& x,
                       const Eigen::VectorXd& u) const;

  int m() const { return m_; }
  int N() const { return N_; }

 private:
  int m_, N_;
  Eigen::MatrixXd A_, B_;
  Eigen::VectorXd b_;
  Eigen::VectorXd w1_, w2_;  // weights on [q; qd]
  Eigen::MatrixXd cp_;       // p x m end-effector rows on q
  Eigen::VectorXd h_;        // their upper bounds
  Eigen::VectorXd q_center_, v_lo_, v_hi_;
  double amplitude_rad_, omega_rad_s_, phase_rad_;
  Eigen::VectorXd x_init_;
};

// MpcShapedQpGenerator(m, N, seed).Make(0, initial_state()).
OcpQp MakeMpcShapedQp(int m, int N, uint64_t seed);

}  // namespace ortholab
