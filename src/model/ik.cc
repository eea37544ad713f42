#include "model/ik.h"

#include <algorithm>

#include "core/error.h"
#include "model/binding.h"

namespace ortholab {

void CheckAxes(JsonReader& r, const std::string& key,
               const std::vector<std::string>& axes) {
  if (axes.empty()) r.Fail(key, "expected at least one of x, y, z");
  for (size_t i = 0; i < axes.size(); ++i) {
    const std::string& a = axes[i];
    if ((a != "x" && a != "y" && a != "z") ||
        std::count(axes.begin(), axes.end(), a) > 1) {
      r.Fail(key + "." + std::to_string(i),
             "expected distinct axes among x, y, z, got \"" + a + "\"");
    }
  }
}

DampedLeastSquaresIk::DampedLeastSquaresIk(const IkConfig& config)
    : config_(config) {
  ORTHOLAB_CHECK(!config.joints.empty(), "IK needs at least one joint");
  ORTHOLAB_CHECK(config.posture_rad.empty() ||
                     config.posture_rad.size() == config.joints.size(),
                 "expected " + std::to_string(config.joints.size()) +
                     " posture entries, got " +
                     std::to_string(config.posture_rad.size()));
  for (const auto& a : config.axes) axes_.push_back(a[0] - 'x');
}

void DampedLeastSquaresIk::Reset(const mjModel* m, const std::string& prefix) {
  model_ = m;
  site_ = mj_name2id(m, mjOBJ_SITE, config_.site.c_str());
  if (site_ < 0) {
    throw InputError("", JoinPath(prefix, "site"),
                     "the model has no site '" + config_.site + "'");
  }
  joints_.clear();
  qpos_adr_.clear();
  dofs_.clear();
  for (size_t i = 0; i < config_.joints.size(); ++i) {
    const int j = BindScalarJoint(
        m, config_.joints[i], JoinPath(prefix, "joints." + std::to_string(i)));
    joints_.push_back(j);
    qpos_adr_.push_back(m->jnt_qposadr[j]);
    dofs_.push_back(m->jnt_dofadr[j]);
  }
  data_.reset(mj_makeData(m));
  jacp_.assign(3 * m->nv, 0.0);
  posture_set_ = false;
}

void DampedLeastSquaresIk::Kinematics(const Eigen::VectorXd& q,
                                      Eigen::Vector3d* p, Eigen::MatrixXd* J) {
  mjData* d = data_.get();
  for (int i = 0; i < size(); ++i) d->qpos[qpos_adr_[i]] = q(i);
  // mj_jac needs cdof and subtree_com (mj_comPos) besides the poses.
  mj_kinematics(model_, d);
  mj_comPos(model_, d);
  *p = Eigen::Map<const Eigen::Vector3d>(d->site_xpos + 3 * site_);
  if (J == nullptr) return;
  mj_jacSite(model_, d, jacp_.data(), nullptr, site_);
  J->resize(axes_.size(), size());
  for (size_t r = 0; r < axes_.size(); ++r) {
    for (int c = 0; c < size(); ++c)
      (*J)(r, c) = jacp_[axes_[r] * model_->nv + dofs_[c]];
  }
}

Eigen::VectorXd DampedLeastSquaresIk::Clamp(Eigen::VectorXd q) const {
  for (int i = 0; i < size(); ++i) {
    const int j = joints_[i];
    if (model_->jnt_limited[j]) {
      q(i) = std::clamp(q(i), model_->jnt_range[2 * j],
                        model_->jnt_range[2 * j + 1]);
    }
  }
  return q;
}

Eigen::Vector3d DampedLeastSquaresIk::SitePosition(const mjData* state,
                                                   const Eigen::VectorXd& q) {
  ORTHOLAB_CHECK(model_ != nullptr, "IK used before Reset");
  mju_copy(data_->qpos, state->qpos, model_->nq);
  Eigen::Vector3d p;
  Kinematics(q, &p, nullptr);
  return p;
}

IkSolution DampedLeastSquaresIk::Solve(const mjData* state,
                                       const Eigen::VectorXd& q_start,
                                       const Eigen::Vector3d& target_m,
                                       const Eigen::Vector3d& pd_mps,
                                       double dt_s) {
  ORTHOLAB_CHECK(model_ != nullptr, "IK used before Reset");
  ORTHOLAB_CHECK(q_start.size() == size(),
                 "expected " + std::to_string(size()) + " joints, got " +
                     std::to_string(q_start.size()));
  if (!posture_set_) {
    posture_rad_ = config_.posture_rad.empty()
                       ? q_start
                       : Eigen::Map<const Eigen::VectorXd>(
                             config_.posture_rad.data(), size());
    posture_set_ = true;
  }
  // Joints outside the subset stay where the observed state has them.
  mju_copy(data_->qpos, state->qpos, model_->nq);
  const int k = static_cast<int>(axes_.size());
  Eigen::VectorXd target(k), pd(k);
  for (int r = 0; r < k; ++r) {
    target(r) = target_m(axes_[r]);
    pd(r) = pd_mps(axes_[r]);
  }
  auto error = [&](const Eigen::Vector3d& p) {
    Eigen::VectorXd e(k);
    for (int r = 0; r < k; ++r) e(r) = target(r) - p(axes_[r]);
    return e;
  };
  const double lambda2 = config_.damping_m * config_.damping_m;
  auto dls = [&](const Eigen::MatrixXd& J, const Eigen::VectorXd& v) {
    Eigen::MatrixXd A = J * J.transpose();
    A.diagonal().array() += lambda2;
    return Eigen::VectorXd(J.transpose() * A.ldlt().solve(v));
  };
  // The exact null-space projector I - J+ J (not the damped one), so the
  // posture motion does not move the site to first order.
  auto null_space = [&](const Eigen::MatrixXd& J) {
    Eigen::MatrixXd pinv = J.completeOrthogonalDecomposition().pseudoInverse();
    return Eigen::MatrixXd(Eigen::MatrixXd::Identity(size(), size()) -
                           pinv * J);
  };

  IkSolution s;
  Eigen::VectorXd q = q_start;
  Eigen::Vector3d p;
  Eigen::MatrixXd J;
  Kinematics(q, &p, &J);
  if (config_.posture_gain_1ps > 0 && dt_s > 0) {
    q = Clamp(q + null_space(J) *
                      (config_.posture_gain_1ps * dt_s * (posture_rad_ - q)));
    Kinematics(q, &p, &J);
  }
  Eigen::VectorXd e = error(p);
  while (e.norm() > config_.tolerance_m &&
         s.iterations < config_.max_iterations) {
    Eigen::VectorXd dq = dls(J, e);
    const double largest = dq.cwiseAbs().maxCoeff();
    if (largest > config_.max_step_rad) dq *= config_.max_step_rad / largest;
    q = Clamp(q + dq);
    Kinematics(q, &p, &J);
    e = error(p);
    ++s.iterations;
  }
  s.q_rad = q;
  s.error_m = e.norm();
  s.qd_radps = dls(J, pd);
  if (config_.posture_gain_1ps > 0) {
    s.qd_radps +=
        null_space(J) * (config_.posture_gain_1ps * (posture_rad_ - q));
  }
  return s;
}

}  // namespace ortholab
