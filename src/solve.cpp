// The pieces of solve() that are not templated on the caller's random generator.
#include <time.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "core.h"

namespace qpik {

double now() {
  timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

void integrate(const mjModel* model, mjData* data, const double* dq, double* previous) {
  mj_integratePos(model, data->qpos, dq, 1.0);
  mju_copy(previous, dq, model->nv);
  mj_kinematics(model, data);
  mj_comPos(model, data);
}

void forget_previous(int nv, double* previous) {
  std::fill(previous, previous + nv, std::numeric_limits<double>::quiet_NaN());
}

// The largest of the goal tasks' position and orientation errors (0 without goals).
void goal_errors(Plan& plan, double* errors, double* scratch) {
  const State state{plan.model(), plan.data(), 0.0};
  double position = 0.0, orientation = 0.0;
  for (int t = 0; t < plan.task_count(); ++t) {
    double goal[2];
    if (plan.task(t).goal_error(state, scratch, goal)) {
      position = std::fmax(position, goal[0]);
      orientation = std::fmax(orientation, goal[1]);
    }
  }
  errors[0] = position, errors[1] = orientation;
}

}  // namespace qpik
