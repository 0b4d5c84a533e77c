// The pieces of track() that are not templated on the caller's retry.
#include "track.h"

#include <algorithm>
#include <cmath>

namespace qpik {

// As qpik.step.binding: a row binds where |multiplier| > tol, tol = kBoundTolerance max(1,
// max |c|); a limit's bound where it is the final bound, the step is at it (within
// kBoundTolerance max(1, |bound|)), and the multiplier pushes against it (< −tol below, > tol
// above).
void mark_binding(const Plan& plan, const double* record, double* linear, unsigned char* bound) {
  const Layout& l = plan.layout();
  const int nv = l.nv;
  const double* multipliers = record + l.multipliers;
  const int inequalities = static_cast<int>(record[l.in_count]);
  const double* end = multipliers + nv + l.equalities + inequalities;
  // Every test below asks |multiplier| > tol > 0: none binds where all are 0 (an interior step).
  if (std::all_of(multipliers, end, [](double value) { return value == 0.0; })) return;
  mju_mulMatTVec(linear, record + l.jacobian, record + l.target, l.rows, nv);  // −c = Aᵀb
  double largest = 0.0;
  for (int j = 0; j < nv; ++j) largest = std::fmax(largest, std::fabs(linear[j]));
  const double tolerance = kBoundTolerance * std::fmax(1.0, largest);
  const double* equality = multipliers + nv;
  const double* inequality = equality + l.equalities;
  const double* in_labels = record + l.in_labels;
  const double* own = record + l.own_bounds;
  const double* dq = record + l.dq;
  int row = 0, label = 0;
  for (int i = 0; i < plan.limit_count(); ++i) {
    const LimitKernel& limit = plan.limit(i);
    for (int k = 0; k < limit.equalities(); ++k, ++row) {
      if (std::fabs(equality[row]) > tolerance) bound[i] = 1;
    }
    // The step's inequality rows name their labels, limit by limit, in the limits' order.
    const int labels_end = label + limit.inequality_labels();
    for (int k = 0; k < inequalities; ++k) {
      const int source = static_cast<int>(in_labels[k]);
      if (source >= label && source < labels_end && std::fabs(inequality[k]) > tolerance) {
        bound[i] = 1;
      }
    }
    label = labels_end;
    const int n = limit.bounded();
    const int* dofs = limit.dofs();
    for (int k = 0; k < n; ++k) {
      const int dof = dofs[k];
      const double lower = record[l.lower + dof], upper = record[l.upper + dof];
      const bool at_lower = std::fabs(dq[dof] - lower) <= kBoundTolerance * std::fmax(1.0, std::fabs(lower));
      const bool at_upper = std::fabs(dq[dof] - upper) <= kBoundTolerance * std::fmax(1.0, std::fabs(upper));
      if ((own[k] == lower && at_lower && multipliers[dof] < -tolerance) ||
          (own[n + k] == upper && at_upper && multipliers[dof] > tolerance)) {
        bound[i] = 1;
      }
    }
    own += 2 * n;
  }
}

void error_norms(Plan& plan, double dt, double* errors, double* scratch) {
  const mjModel* model = plan.model();
  double* previous = plan.previous();
  const bool moved = model->nv > 0 && !std::isnan(previous[0]);  // as Plan::step
  const State state{model, plan.data(), dt, moved ? previous : nullptr};
  for (int t = 0; t < plan.task_count(); ++t) {
    TaskKernel& task = plan.task(t);
    task.error(state, scratch);
    double squares = 0.0;
    for (int r = 0; r < task.size(); ++r) squares += scratch[r] * scratch[r];
    errors[t] = std::sqrt(squares);
  }
}

}  // namespace qpik
