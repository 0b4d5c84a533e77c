// RelativePoseTask: the frame f in the root r, R = R_rᵀ R_f, p = R_rᵀ (p_f − p_r);
// e = [p_target − p; log(R_target Rᵀ)],
// J = [R_rᵀ (J_p,f − J_p,r + [p_f − p_r]× J_ω,r); J_r⁻¹(e_R) R_rᵀ (J_ω,f − J_ω,r)].
#include "core.h"

namespace qpik {
namespace {

class RelativePoseTask final : public TaskKernel {
 public:
  RelativePoseTask(int nv, Frame frame, Frame root, std::vector<double> cost, double gain,
                   bool has_orientation)
      : TaskKernel(std::move(cost), gain, false),
        frame_(frame),
        root_(root),
        has_orientation_(has_orientation),
        frame_linear_(3 * nv),
        frame_angular_(3 * nv),
        root_linear_(3 * nv),
        root_angular_(3 * nv) {}

  // RelativePoseTask.transform_target_to_root (4x4, row-major)
  void set_target(const double* values, int size) override {
    expect_target(size, 16);
    split_transform(values, position_, quaternion_);
  }

  bool goal_error(const State& state, double* scratch, double* errors) override {
    return frame_goal_error(state, scratch, errors);
  }

  void error(const State& state, double* error) override {
    const double *frame_position, *frame_rotation, *root_position, *root_rotation;
    frame_.pose(state.data, &frame_position, &frame_rotation);
    root_.pose(state.data, &root_position, &root_rotation);
    double offset[3], position[3], rotation[9];
    mju_sub3(offset, frame_position, root_position);
    mju_mulMatTVec3(position, root_rotation, offset);
    mju_sub3(error, position_, position);
    mju_mulMatTMat(rotation, root_rotation, frame_rotation, 3, 3, 3);
    orientation_error(quaternion_, rotation, error + 3);
  }

  void jacobian(const State& state, const double* error, double* jacobian) override {
    const int nv = state.model->nv;
    double* fl = frame_linear_.data();
    double* fa = frame_angular_.data();
    double* rl = root_linear_.data();
    double* ra = root_angular_.data();
    frame_.jacobian(state, fl, fa);
    root_.jacobian(state, rl, ra);
    const double *frame_position, *frame_rotation, *root_position, *root_rotation;
    frame_.pose(state.data, &frame_position, &frame_rotation);
    root_.pose(state.data, &root_position, &root_rotation);
    double offset[3];
    mju_sub3(offset, frame_position, root_position);
    // fl ← J_p,f − J_p,r + [p_f − p_r]× J_ω,r;  fa ← J_ω,f − J_ω,r (column by column)
    for (int j = 0; j < nv; ++j) {
      const double w[3] = {ra[j], ra[nv + j], ra[2 * nv + j]};
      double cross[3];
      mju_cross(cross, offset, w);
      for (int i = 0; i < 3; ++i) {
        fl[i * nv + j] = fl[i * nv + j] - rl[i * nv + j] + cross[i];
        fa[i * nv + j] -= ra[i * nv + j];
      }
    }
    mju_mulMatTMat(jacobian, root_rotation, fl, 3, 3, nv);
    if (!has_orientation_) {
      mju_mulMatTMat(jacobian + 3 * nv, root_rotation, fa, 3, 3, nv);
      return;
    }
    mju_mulMatTMat(ra, root_rotation, fa, 3, 3, nv);
    double inverse[9];
    right_jacobian_inverse(error + 3, inverse);
    mju_mulMatMat(jacobian + 3 * nv, inverse, ra, 3, 3, nv);
  }

 private:
  Frame frame_, root_;
  bool has_orientation_;
  double position_[3] = {0, 0, 0};
  double quaternion_[4] = {1, 0, 0, 0};
  std::vector<double> frame_linear_, frame_angular_, root_linear_, root_angular_;
};

std::unique_ptr<TaskKernel> make(const Parameters& p, const mjModel* m) {
  const Frame frame{p.integer("kind"), p.integer("id")};
  const Frame root{p.integer("root_kind"), p.integer("root_id")};
  return std::make_unique<RelativePoseTask>(m->nv, frame, root, p.doubles("cost", 6),
                                            p.number("gain"), p.flag("has_orientation"));
}

QPIK_TASK_KERNEL("relative_pose", make);

}  // namespace
}  // namespace qpik
