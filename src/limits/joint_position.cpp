// JointPositionLimit: min(0, g (q_min − q)) ≤ dq ≤ max(0, g (q_max − q)) on hinges and slides;
// on a ball joint of angle θ = ‖φ‖, φ = log ξ, distance d = θ_max − m − θ to its limit:
//   |δ_i| ≤ b = max(g d / √3, s θ_max), and, where g d / √3 < s θ_max and θ ≥ θ_axis, the rows
//   (φ̂ ± β_t u_k)ᵀ δ ≤ max(0, g (d − w)), β_t = β clip((w − d) / w, 0, 1) (one row φ̂ᵀ δ while
//   β_t = 0), u₁ = φ̂ × e / ‖φ̂ × e‖ (e the axis of φ̂'s smallest component), u₂ = φ̂ × u₁.
#include <cmath>

#include "core.h"

namespace qpik {
namespace {

// The limited ball joints: qpos and first DOF of each, largest angle θ_max, tilt β and band w
// of its rows; the margin m, BALL_SLIDE s and BALL_AXIS_ANGLE θ_axis.
struct Balls {
  std::vector<int> qpos, dofs;
  std::vector<double> max, tilt, band;
  double margin = 0.0, slide = 0.0, axis_angle = 0.0;
};

class JointPositionLimit final : public LimitKernel {
 public:
  JointPositionLimit(std::vector<int> qpos, std::vector<int> dofs, std::vector<double> low,
                     std::vector<double> high, double gain, Balls balls)
      : qpos_(std::move(qpos)),
        dofs_(std::move(dofs)),
        low_(std::move(low)),
        high_(std::move(high)),
        gain_(gain),
        balls_(std::move(balls)),
        angles_(balls_.qpos.size()),
        axes_(3 * balls_.qpos.size()) {}

  int bounded() const override { return static_cast<int>(dofs_.size()); }
  const int* dofs() const override { return dofs_.data(); }
  int inequalities() const override { return 4 * count(); }
  int inequality_labels() const override { return count(); }

  void bounds(const State& state, double* lower, double* upper) override {
    const double* q = state.data->qpos;
    const int scalars = static_cast<int>(qpos_.size());
    for (int i = 0; i < scalars; ++i) {
      // g (1 − 2⁻⁵²)(q_end − q): one or two ulps inside, so q + Δq cannot round past the end
      const double shrink = gain_ * (1.0 - 0x1p-52);
      const double below = shrink * (low_[i] - q[qpos_[i]]), above = shrink * (high_[i] - q[qpos_[i]]);
      lower[i] = smaller(below, 0.0);
      upper[i] = larger(above, 0.0);
    }
    for (int i = 0; i < count(); ++i) {
      const double box =
          std::fmax(gain_ * distance(state, i) / std::sqrt(3.0), balls_.slide * balls_.max[i]);
      for (int k = 0; k < 3; ++k) {
        lower[scalars + 3 * i + k] = -box;
        upper[scalars + 3 * i + k] = box;
      }
    }
  }

  int inequality(const State& state, double* matrix, double* vector, int* labels) override {
    const int nv = state.model->nv;
    int rows = 0;
    for (int i = 0; i < count(); ++i) {
      const double d = distance(state, i), angle = angles_[i];
      if (angle < balls_.axis_angle ||
          gain_ * d / std::sqrt(3.0) >= balls_.slide * balls_.max[i]) {
        continue;  // the box holds it
      }
      double axis[3];
      for (int k = 0; k < 3; ++k) axis[k] = axes_[3 * i + k] / angle;
      const double band = balls_.band[i];
      const double tilt = balls_.tilt[i] * std::fmin(1.0, std::fmax(0.0, (band - d) / band));
      double normals[4][3] = {};
      int n = 1;
      if (tilt > 0.0) {
        int smallest = 0;
        for (int k = 1; k < 3; ++k) {
          if (std::fabs(axis[k]) < std::fabs(axis[smallest])) smallest = k;
        }
        double helper[3] = {0, 0, 0};
        helper[smallest] = 1.0;
        mju_cross(normals[0], axis, helper);
        const double length = std::sqrt(mju_dot3(normals[0], normals[0]));
        for (int k = 0; k < 3; ++k) normals[0][k] /= length;
        mju_cross(normals[1], axis, normals[0]);
        for (int k = 0; k < 3; ++k) normals[2][k] = -normals[0][k], normals[3][k] = -normals[1][k];
        n = 4;
      }
      const int dof = balls_.dofs[i];
      for (int r = 0; r < n; ++r, ++rows) {
        double* line = matrix + rows * nv;
        mju_zero(line, nv);
        for (int k = 0; k < 3; ++k) line[dof + k] = axis[k] + tilt * normals[r][k];
        vector[rows] = std::fmax(0.0, gain_ * (d - band));
        labels[rows] = i;
      }
    }
    return rows;
  }

 private:
  int count() const { return static_cast<int>(balls_.qpos.size()); }

  // d = θ_max − m − θ of ball i, with φ (axes_) and θ (angles_) kept for the rows.
  double distance(const State& state, int i) {
    double unit[4];
    mju_copy4(unit, state.data->qpos + balls_.qpos[i]);
    const double norm = std::sqrt(mju_dot(unit, unit, 4));
    for (int k = 0; k < 4; ++k) unit[k] /= norm;
    double* phi = axes_.data() + 3 * i;
    mju_quat2Vel(phi, unit, 1.0);
    angles_[i] = std::sqrt(mju_dot3(phi, phi));
    return balls_.max[i] - balls_.margin - angles_[i];
  }

  std::vector<int> qpos_, dofs_;
  std::vector<double> low_, high_;
  double gain_;
  Balls balls_;
  std::vector<double> angles_, axes_;
};

// The scalar joints' qpos, their low and high ends (less the margin) and the DOFs bounded (the
// scalar joints', then three per ball joint).
std::unique_ptr<LimitKernel> make(const Parameters& p, const mjModel*) {
  std::vector<int> qpos = p.ints("qpos");
  const int scalars = static_cast<int>(qpos.size());
  Balls balls;
  balls.qpos = p.ints("ball_qpos");
  const int count = static_cast<int>(balls.qpos.size());
  balls.dofs = p.ints("ball_dofs", count);
  balls.max = p.doubles("ball_max", count);
  balls.tilt = p.doubles("ball_tilt", count);
  balls.band = p.doubles("ball_band", count);
  balls.margin = p.number("margin");
  balls.slide = p.number("slide");
  balls.axis_angle = p.number("axis_angle");
  return std::make_unique<JointPositionLimit>(
      std::move(qpos), p.ints("dofs", scalars + 3 * count), p.doubles("low", scalars),
      p.doubles("high", scalars), p.number("gain"), std::move(balls));
}

QPIK_LIMIT_KERNEL("joint_position", make);

}  // namespace
}  // namespace qpik
