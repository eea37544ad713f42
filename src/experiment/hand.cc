#include "experiment/hand.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"

namespace ortholab {

HandSpec ParseHand(JsonReader& r, const std::string& spec_dir) {
  HandSpec h;
  ConfigReader::ReadNested(r, &h);
  for (size_t i = 0; i < h.path.size(); ++i) {
    ResolveSignal(h.path[i], spec_dir, r.file(),
                  JoinPath(r.PathOf("path"), std::to_string(i)));
  }
  return h;
}

Json HandToJson(const HandSpec& h) { return WriteConfig(h); }

BoundHand::BoundHand(const HandSpec& spec, const mjModel* m,
                     const std::string& file, const std::string& path)
    : spec_(spec) {
  body_ = mj_name2id(m, mjOBJ_BODY, spec.body.c_str());
  if (body_ <= 0) {
    throw InputError(
        file, JoinPath(path, "body"),
        "expected a moving body of the model, got '" + spec.body + "'");
  }
  site_ = mj_name2id(m, mjOBJ_SITE, spec.site.c_str());
  if (site_ < 0) {
    throw InputError(file, JoinPath(path, "site"),
                     "the model has no site '" + spec.site + "'");
  }
  if (!spec.mocap.empty()) {
    int b = mj_name2id(m, mjOBJ_BODY, spec.mocap.c_str());
    if (b < 0 || m->body_mocapid[b] < 0) {
      throw InputError(file, JoinPath(path, "mocap"),
                       "expected a mocap body, got '" + spec.mocap + "'");
    }
    mocap_ = m->body_mocapid[b];
  }
  delay_steps_ =
      static_cast<int>(std::lround(spec.reaction_s / m->opt.timestep));
  seen_.assign(6 * static_cast<size_t>(delay_steps_ + 1), 0.0);
}

void BoundHand::Start(const mjData* d) {
  for (int i = 0; i < 3; ++i) origin_m_[i] = d->site_xpos[3 * site_ + i];
  target_m_ = Target(0.0);
  force_N_ = {0, 0, 0};
  steps_ = 0;
}

std::array<double, 3> BoundHand::Target(double t_s) const {
  std::array<double, 3> p;
  for (int i = 0; i < 3; ++i) {
    p[i] = EvaluateSignal(spec_.path[i], t_s) +
           (spec_.relative ? origin_m_[i] : 0.0);
  }
  return p;
}

void BoundHand::MoveIntention(mjData* d, double t_s) const {
  if (mocap_ < 0) return;
  std::array<double, 3> p = Target(t_s);
  for (int i = 0; i < 3; ++i) d->mocap_pos[3 * mocap_ + i] = p[i];
}

void BoundHand::ApplyForce(const mjModel* m, mjData* d, double t_s) {
  target_m_ = Target(t_s);
  // The intention's velocity by a central difference: exact for the
  // piecewise-linear paths away from their corners, O(h^2) for smooth ones.
  const double h = 1e-4;
  std::array<double, 3> ahead = Target(t_s + h);
  std::array<double, 3> behind = Target(t_s >= h ? t_s - h : 0.0);
  const double span = t_s >= h ? 2 * h : h + t_s;
  mjtNum vel6[6];
  mj_objectVelocity(m, d, mjOBJ_SITE, site_, vel6, 0);  // world frame
  mjtNum* xfrc = d->xfrc_applied + 6 * body_;
  const mjtNum* p = d->site_xpos + 3 * site_;
  // What the hand sees: the grip now, or delay_steps_ steps ago (its
  // first position before then). Slot k mod (n + 1) holds step k.
  const double* seen = nullptr;
  double now[6] = {p[0], p[1], p[2], vel6[3], vel6[4], vel6[5]};
  if (delay_steps_ == 0) {
    seen = now;
  } else {
    const size_t slots = static_cast<size_t>(delay_steps_ + 1);
    if (steps_ == 0) {
      for (size_t s = 0; s < slots; ++s)
        std::copy(now, now + 6, seen_.begin() + 6 * s);
    }
    std::copy(now, now + 6, seen_.begin() + 6 * (steps_ % slots));
    const long then = steps_ < delay_steps_ ? 0 : steps_ - delay_steps_;
    seen = &seen_[6 * (then % slots)];
  }
  ++steps_;
  for (int i = 0; i < 3; ++i) {
    double v_target = (ahead[i] - behind[i]) / span;
    force_N_[i] = !spec_.axes[i]
                      ? 0.0
                      : spec_.stiffness_Npm * (target_m_[i] - seen[i]) +
                            spec_.damping_Nspm * (v_target - seen[3 + i]);
    xfrc[i] = force_N_[i];
  }
  // xfrc_applied acts at the body's centre of mass: add the moment of the
  // force applied at the site.
  mjtNum arm[3], moment[3];
  mju_sub3(arm, p, d->xipos + 3 * body_);
  mjtNum f[3] = {force_N_[0], force_N_[1], force_N_[2]};
  mju_cross(moment, arm, f);
  for (int i = 0; i < 3; ++i) xfrc[3 + i] = moment[i];
}

}  // namespace ortholab
