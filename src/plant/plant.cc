#include "plant/plant.h"

#include <algorithm>
#include <cstddef>
#include <cstring>
#include <memory>
#include <utility>

#include "core/error.h"
#include "core/text.h"

namespace ortholab {
namespace {

// MuJoCo's message on one line: trimmed, inner newlines as spaces.
std::string OneLine(const char* message) {
  std::string s(Trim(message));
  std::replace(s.begin(), s.end(), '\n', ' ');
  return s;
}

}  // namespace

ModelPtr LoadModel(const std::string& mjcf_path) {
  char error[1024] = "";
  mjModel* m = mj_loadXML(mjcf_path.c_str(), nullptr, error, sizeof(error));
  if (m == nullptr) {
    throw InputError(mjcf_path, "",
                     "MuJoCo could not load the model: " + OneLine(error));
  }
  return ModelPtr(m);
}

ModelPtr LoadModelFromString(const std::string& xml) {
  // mj_loadXML reads files only; MuJoCo 2.2.2 has no string loader, so go
  // through its virtual file system.
  // mjVFS holds thousands of file names: too big for the stack.
  auto vfs_owner = std::make_unique<mjVFS>();
  mjVFS& vfs = *vfs_owner;
  mj_defaultVFS(&vfs);
  const char* name = "inline_model.xml";
  if (mj_makeEmptyFileVFS(&vfs, name, static_cast<int>(xml.size())) != 0) {
    mj_deleteVFS(&vfs);
    throw InputError("(inline model)", "", "cannot allocate a VFS file");
  }
  int idx = mj_findFileVFS(&vfs, name);
  std::memcpy(vfs.filedata[idx], xml.data(), xml.size());
  char error[1024] = "";
  mjModel* m = mj_loadXML(name, &vfs, error, sizeof(error));
  mj_deleteVFS(&vfs);
  if (m == nullptr) {
    throw InputError("(inline model)", "",
                     "MuJoCo could not load the model: " + OneLine(error));
  }
  return ModelPtr(m);
}

namespace {
void IgnoreWarning(const char*) {}
}  // namespace

void SilenceMujocoWarnings() { mju_user_warning = IgnoreWarning; }

std::string ObjectName(const mjModel* m, mjtObj type, int id) {
  const char* n = mj_id2name(m, type, id);
  if (n != nullptr && n[0] != '\0') return n;
  const char* prefix = mju_type2Str(type);
  return (prefix != nullptr ? prefix : "object") + std::to_string(id);
}

namespace {

// The sensordata channels' names (PlantView::channel_name), in order.
std::vector<std::string> SensorChannelNames(const mjModel* m) {
  std::vector<std::string> names;
  for (int i = 0; i < m->nsensor; ++i) {
    std::string base_name = ObjectName(m, mjOBJ_SENSOR, i);
    int dim = m->sensor_dim[i];
    for (int k = 0; k < dim; ++k) {
      std::string name = base_name;
      if (dim == 3) {
        name += std::string("_") + "xyz"[k];
      } else if (dim > 1) {
        name += "_" + std::to_string(k);
      }
      names.push_back(std::move(name));
    }
  }
  return names;
}

// Whether two models have the same sizes: the ints before mjModel::opt,
// which fix the layout of the model's buffer and of an mjData's.
bool SameSizes(const mjModel* a, const mjModel* b) {
  return std::memcmp(a, b, offsetof(mjModel, opt)) == 0;
}

}  // namespace

PlantView::PlantView(const mjModel* base, std::string mjcf_path)
    : model_(mj_copyModel(nullptr, base)),
      data_(mj_makeData(model_.get())),
      mjcf_path_(std::move(mjcf_path)) {
  ORTHOLAB_CHECK(model_ && data_, "mj_copyModel/mj_makeData failed");
  channel_names_ = SensorChannelNames(model_.get());
  // mj_makeData has reset the state; a second mj_resetData would clear all
  // of the data's buffer again (3 MB for spring_1dof).
  mj_forward(model_.get(), data_.get());
}

PlantView::~PlantView() = default;

const mjModel* PlantView::model() const { return model_.get(); }
const mjData* PlantView::GroundTruth() const { return data_.get(); }
double PlantView::time_s() const { return data_->time; }
const std::string& PlantView::mjcf_path() const { return mjcf_path_; }

int PlantView::channel_count() const {
  return static_cast<int>(channel_names_.size());
}

const std::string& PlantView::channel_name(int index) const {
  ORTHOLAB_CHECK(index >= 0 && index < channel_count(),
                 "channel index " + std::to_string(index) + " out of range");
  return channel_names_[index];
}

int PlantView::FindChannel(const std::string& name) const {
  for (size_t i = 0; i < channel_names_.size(); ++i) {
    if (channel_names_[i] == name) return static_cast<int>(i);
  }
  return -1;
}

namespace {

constexpr char kQpos[] = "qpos.";
constexpr char kQvel[] = "qvel.";

bool StartsWith(const std::string& s, const char* prefix) {
  return s.rfind(prefix, 0) == 0;
}

}  // namespace

int Plant::FindOrBindChannel(const std::string& name) {
  int adr = FindChannel(name);
  if (adr >= 0) return adr;
  const bool velocity = StartsWith(name, kQvel);
  if (!velocity && !StartsWith(name, kQpos)) return -1;
  const mjModel* m = model_.get();
  const int j = mj_name2id(m, mjOBJ_JOINT, name.c_str() + 5);
  if (j < 0 || (m->jnt_type[j] != mjJNT_HINGE && m->jnt_type[j] != mjJNT_SLIDE))
    return -1;
  adr = channel_count();
  channel_names_.push_back(name);
  joint_channels_.push_back(
      {adr, j, velocity, velocity ? m->jnt_dofadr[j] : m->jnt_qposadr[j]});
  return adr;
}

std::string PlantView::MissingChannelMessage(const std::string& name) const {
  const mjModel* m = model_.get();
  if (StartsWith(name, kQpos) || StartsWith(name, kQvel)) {
    const std::string joint = name.substr(5);
    const int j = mj_name2id(m, mjOBJ_JOINT, joint.c_str());
    if (j >= 0 &&
        (m->jnt_type[j] == mjJNT_HINGE || m->jnt_type[j] == mjJNT_SLIDE)) {
      return "channel '" + name +
             "' is not bound: the run binds the joint channels the "
             "controller's config, the sensors, metrics and limits name, "
             "before the controller's Reset";
    }
    if (j >= 0) {
      return "channel '" + name + "': joint '" + joint + "' is a " +
             JointTypeName(m->jnt_type[j]) +
             " joint; qpos./qvel. channels exist for hinge and slide joints "
             "only (add a sensor for it, e.g. <ballquat> or <framequat>)";
    }
    std::string joints;
    for (int i = 0; i < m->njnt; ++i) {
      joints += (joints.empty() ? "" : ", ") + ObjectName(m, mjOBJ_JOINT, i);
    }
    return "channel '" + name + "': the model has no joint '" + joint +
           "' (joints: " + (joints.empty() ? "none" : joints) + ")";
  }
  std::string known;
  for (const auto& c : channel_names_) known += (known.empty() ? "" : ", ") + c;
  return "the model has no sensor channel '" + name +
         "' (channels: " + (known.empty() ? "none" : known) +
         "; any hinge or slide joint J also has qpos.J and qvel.J)";
}

Plant::Plant(const mjModel* base, std::string mjcf_path)
    : PlantView(base, std::move(mjcf_path)) {}

void Plant::Reuse(const mjModel* base, std::string mjcf_path) {
  // Same sizes (PlantCache checked): mj_copyModel copies into the buffer.
  mj_copyModel(model_.get(), base);
  channel_names_ = SensorChannelNames(model_.get());
  joint_channels_.clear();
  mjcf_path_ = std::move(mjcf_path);
}

Plant& PlantCache::Acquire(const mjModel* base, const std::string& mjcf_path) {
  for (size_t i = 0; i < plants_.size(); ++i) {
    if (!SameSizes(plants_[i]->model(), base)) continue;
    std::rotate(plants_.begin(), plants_.begin() + i, plants_.begin() + i + 1);
    plants_.front()->Reuse(base, mjcf_path);
    return *plants_.front();
  }
  if (plants_.size() >= kSlots) plants_.pop_back();
  plants_.insert(plants_.begin(), std::make_unique<Plant>(base, mjcf_path));
  return *plants_.front();
}

int Plant::AddDerivedChannel(const std::string& name) {
  if (FindChannel(name) >= 0) {
    throw InputError("", "", "channel '" + name + "' already exists");
  }
  channel_names_.push_back(name);
  return channel_count() - 1;
}

int PlantView::FindActuator(const std::string& name) const {
  return mj_name2id(model_.get(), mjOBJ_ACTUATOR, name.c_str());
}

std::vector<std::string> PlantView::ActuatorNames() const {
  std::vector<std::string> out;
  for (int i = 0; i < model_->nu; ++i) {
    out.push_back(ObjectName(model_.get(), mjOBJ_ACTUATOR, i));
  }
  return out;
}

void ResetData(const mjModel* m, mjData* d) {
  const long njmax = m->njmax;
  const long used = std::clamp<long>(d->maxuse_efc, 0, njmax);
  if (mj_version() != 222 || used == njmax) {
    mj_resetData(m, d);
    return;
  }
  // The buffer but for the two arrays' tails [used^2, njmax^2), in address
  // order (MuJoCo's xmacro order: efc_AR_colind, then efc_AR).
  char* const buffer = static_cast<char*>(d->buffer);
  std::pair<char*, char*> skip[2] = {
      {reinterpret_cast<char*>(d->efc_AR_colind + used * used),
       reinterpret_cast<char*>(d->efc_AR_colind + njmax * njmax)},
      {reinterpret_cast<char*>(d->efc_AR + used * used),
       reinterpret_cast<char*>(d->efc_AR + njmax * njmax)}};
  if (skip[1].first < skip[0].first) std::swap(skip[0], skip[1]);
  std::memset(buffer, 0, skip[0].first - buffer);
  std::memset(skip[0].second, 0, skip[1].first - skip[0].second);
  std::memset(skip[1].second, 0, buffer + d->nbuffer - skip[1].second);
  // The rest of MuJoCo 2.2.2's _resetData: the header, then the defaults
  // (the arrays it zeroes explicitly are zero already).
  d->pstack = 0;
  d->maxuse_stack = 0;
  d->maxuse_con = 0;
  d->maxuse_efc = 0;
  std::memset(d->warning, 0, sizeof(d->warning));
  std::memset(d->timer, 0, sizeof(d->timer));
  std::memset(d->solver, 0, sizeof(d->solver));
  d->solver_iter = 0;
  d->solver_nnz = 0;
  d->solver_fwdinv[0] = d->solver_fwdinv[1] = 0;
  d->ne = d->nf = d->nefc = d->ncon = 0;
  d->time = 0;
  d->energy[0] = d->energy[1] = 0;
  if (m->qpos0) std::memcpy(d->qpos, m->qpos0, m->nq * sizeof(mjtNum));
  if (m->body_mocapid) {
    for (int i = 0; i < m->nbody; ++i) {
      const int id = m->body_mocapid[i];
      if (id < 0) continue;
      mju_copy3(d->mocap_pos + 3 * id, m->body_pos + 3 * i);
      mju_copy4(d->mocap_quat + 4 * id, m->body_quat + 4 * i);
    }
  } else {
    for (int i = 0; i < m->nmocap; ++i) d->mocap_quat[4 * i] = 1.0;
  }
}

void Plant::Reset() {
  mj_resetData(model_.get(), data_.get());
  mj_forward(model_.get(), data_.get());
}

const char* JointTypeName(int type) {
  switch (type) {
    case mjJNT_FREE:
      return "free";
    case mjJNT_BALL:
      return "ball";
    case mjJNT_SLIDE:
      return "slide";
    default:
      return "hinge";
  }
}

}  // namespace ortholab
