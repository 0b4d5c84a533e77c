// PoseTask: e = [p_target − p; log(R_target Rᵀ)], J = [J_p; J_r⁻¹(e_R) J_ω].
#include <cmath>

#include "core.h"

namespace qpik {
namespace {

class PoseTask final : public TaskKernel {
 public:
  PoseTask(const mjModel* model, int kind, int id, std::vector<double> cost, double gain,
           bool has_orientation)
      : TaskKernel(std::move(cost), gain, false),
        frame_{kind, id},
        has_orientation_(has_orientation),
        angular_(3 * model->nv) {
    columns_ = frame_.dofs(model);
  }

  // PoseTask.transform_target_to_world (4x4, row-major)
  void set_target(const double* values, int size) override {
    expect_target(size, 16);
    split_transform(values, position_, quaternion_);
  }

  bool goal_error(const State& state, double* scratch, double* errors) override {
    return frame_goal_error(state, scratch, errors);
  }

  void error(const State& state, double* error) override {
    const double* position;
    const double* rotation;
    frame_.pose(state.data, &position, &rotation);
    mju_sub3(error, position_, position);
    orientation_error(quaternion_, rotation, error + 3);
  }

  // J's columns off the frame's DOFs are zero: J_r⁻¹ J_ω is taken on its DOFs alone.
  void jacobian(const State& state, const double* error, double* jacobian) override {
    const int nv = state.model->nv;
    if (!has_orientation_) {
      frame_.jacobian(state, jacobian, jacobian + 3 * nv);
      return;
    }
    frame_.jacobian(state, jacobian, angular_.data());
    double inverse[9];
    right_jacobian_inverse(error + 3, inverse);
    double* rotation = jacobian + 3 * nv;
    mju_zero(rotation, 3 * nv);
    const double* w = angular_.data();
    for (int j : *columns_) {
      for (int i = 0; i < 3; ++i) {
        const double* line = inverse + 3 * i;
        rotation[i * nv + j] = line[0] * w[j] + line[1] * w[nv + j] + line[2] * w[2 * nv + j];
      }
    }
  }

 private:
  Frame frame_;
  bool has_orientation_;
  double position_[3] = {0, 0, 0};
  double quaternion_[4] = {1, 0, 0, 0};
  std::vector<double> angular_;
};

std::unique_ptr<TaskKernel> make(const Parameters& p, const mjModel* m) {
  return std::make_unique<PoseTask>(m, p.integer("kind"), p.integer("id"), p.doubles("cost", 6),
                                    p.number("gain"), p.flag("has_orientation"));
}

QPIK_TASK_KERNEL("pose", make);

}  // namespace
}  // namespace qpik
