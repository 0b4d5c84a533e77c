// track(): a trajectory of frames, each a set of task targets and a few steps toward them.
#pragma once

#include <algorithm>
#include <cmath>
#include <vector>

#include "core.h"

namespace qpik {

// step.BOUND_TOLERANCE: a DOF this close to a bound [rad or m] is at it, and a multiplier below
// this (relative to max(1, max |c|), c = −Aᵀb) is zero.
constexpr double kBoundTolerance = 1e-9;

// The targets of one task over the frames: frame f's kernel target at values + f * size.
struct TaskTargets {
  int task;
  const double* values;
  int size;
};

// What track() records per frame: q after it (nq), the displacement of its last step (nv),
// each task's ‖e‖ after it, and for each limit whether it bound in any of its steps.
struct Track {
  std::vector<double> q, dq, errors;
  std::vector<unsigned char> bound;
};

// bound[i] ← bound[i] or limit i has a bound or row that binds in a step's record: qpik.step's
// binding() on the compiled record (its multipliers and the limits' own bounds); linear is
// scratch of nv values.
void mark_binding(const Plan& plan, const double* record, double* linear, unsigned char* bound);

// ‖e‖ of each task at the plan's state into errors (task_count values); scratch as large as the
// largest task's error.
void error_norms(Plan& plan, double dt, double* errors, double* scratch);

// Frames [0, frames): each task's target from its row, then steps_per_frame steps, each
// integrated. retry(frame, bound) takes a step DAQP did not solve (or whose answer breaks a row)
// as the Python path takes it, integrates it and marks the limits that bound; it throws where
// that has no solution either. poll() after each frame may throw to stop the loop (Ctrl-C).
template <class Retry, class Poll>
Track track(Plan& plan, const std::vector<TaskTargets>& targets, int frames,
            int steps_per_frame, double dt, double damping, const double* adaptive,
            Retry&& retry, Poll&& poll) {
  const mjModel* model = plan.model();
  mjData* data = plan.data();
  const int nq = model->nq, nv = model->nv, tasks = plan.task_count();
  const int limits = plan.limit_count();
  int largest = 1;
  for (int t = 0; t < tasks; ++t) largest = std::max(largest, plan.task(t).size());
  std::vector<double> record(plan.layout().size), scratch(std::max(largest, nv));
  Track out;
  out.q.resize(static_cast<std::size_t>(frames) * nq);
  out.dq.resize(static_cast<std::size_t>(frames) * nv);
  out.errors.resize(static_cast<std::size_t>(frames) * tasks);
  out.bound.assign(static_cast<std::size_t>(frames) * limits, 0);
  for (int f = 0; f < frames; ++f) {
    for (const TaskTargets& target : targets) {
      plan.task(target.task).set_target(target.values + static_cast<std::size_t>(f) * target.size,
                                        target.size);
    }
    unsigned char* bound = out.bound.data() + static_cast<std::size_t>(f) * limits;
    for (int s = 0; s < steps_per_frame; ++s) {
      if (plan.step(dt, damping, adaptive, record.data()) < 1) {
        retry(f, bound);
        continue;
      }
      mark_binding(plan, record.data(), scratch.data(), bound);
      integrate(model, data, record.data() + plan.layout().dq, plan.previous());
    }
    mju_copy(out.q.data() + static_cast<std::size_t>(f) * nq, data->qpos, nq);
    mju_copy(out.dq.data() + static_cast<std::size_t>(f) * nv, plan.previous(), nv);
    error_norms(plan, dt, out.errors.data() + static_cast<std::size_t>(f) * tasks,
                scratch.data());
    poll();
  }
  return out;
}

}  // namespace qpik
