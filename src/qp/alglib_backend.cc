// The ALGLIB backend module (libortholab_alglib.so): the sparse QP of
// qp/alglib_backend.h handed to ALGLIB's minqp interior-point methods. The
// only code that sees ALGLIB; never linked into libortholab.
#include "qp/alglib_backend.h"

#include <optimization.h>

#include <cmath>

namespace {

// ALGLIB's CRS matrix of `t` (rows x cols).
void ToSparse(const OrtholabAlglibSparse& t, int rows, int cols,
              alglib::sparsematrix* out) {
  alglib::sparsecreate(rows, cols, t.nnz, *out);
  for (int i = 0; i < t.nnz; ++i)
    alglib::sparseset(*out, t.row[i], t.col[i], t.val[i]);
  alglib::sparseconverttocrs(*out);
}

int Solve(const OrtholabAlglibProblem& p, OrtholabAlglibResult* out) {
  const int n = p.n, m = p.m;
  alglib::sparsematrix H;
  ToSparse(p.H, n, n, &H);

  alglib::real_1d_array bndl, bndu;
  bndl.setcontent(n, p.bndl);
  bndu.setcontent(n, p.bndu);

  alglib::sparsematrix A;
  ToSparse(p.A, m > 0 ? m : 1, n, &A);
  alglib::real_1d_array al, au;
  al.setcontent(m > 0 ? m : 1, p.al);
  au.setcontent(m > 0 ? m : 1, p.au);

  // Natural scale of each variable: 1/sqrt(H_ii), the size of a step that
  // changes the cost by O(1), so weights spread over decades do not skew
  // the IPM's stopping test; 1 where the variable has no cost.
  alglib::real_1d_array scale;
  scale.setlength(n);
  for (int j = 0; j < n; ++j) {
    const double h = alglib::sparsegetdiagonal(H, j);
    scale[j] = h > 0.0 ? 1.0 / std::sqrt(h) : 1.0;
  }

  alglib::minqpstate state;
  alglib::minqpcreate(n, state);
  alglib::minqpsetquadratictermsparse(state, H, /*isupper=*/true);
  alglib::real_1d_array c;
  c.setcontent(n, p.c);
  alglib::minqpsetlinearterm(state, c);
  alglib::minqpsetbc(state, bndl, bndu);
  if (m > 0) alglib::minqpsetlc2(state, A, al, au, m);
  alglib::minqpsetscale(state, scale);
  // No minqpsetstartingpoint: the IPMs ignore it, so warm start is moot.
  if (p.dense_ipm) {
    alglib::minqpsetalgodenseipm(state, p.tolerance);
  } else {
    alglib::minqpsetalgosparseipm(state, p.tolerance);
  }
  alglib::minqpoptimize(state);
  alglib::real_1d_array z;
  alglib::minqpreport rep;
  alglib::minqpresults(state, z, rep);

  out->termination = static_cast<int>(rep.terminationtype);
  out->iterations = static_cast<int>(rep.inneriterationscount);
  if (z.length() != n) return 2;
  for (int j = 0; j < n; ++j) out->z[j] = z[j];
  out->have_lag = rep.lagbc.length() == n && rep.laglc.length() >= m;
  if (out->have_lag) {
    for (int j = 0; j < n; ++j) out->lagbc[j] = rep.lagbc[j];
    for (int i = 0; i < m; ++i) out->laglc[i] = rep.laglc[i];
  }
  return 0;
}

}  // namespace

// No exception leaves the module: the caller sees a code.
extern "C" __attribute__((visibility("default"))) int ortholab_alglib_solve_v1(
    const OrtholabAlglibProblem* problem, OrtholabAlglibResult* result) {
  try {
    return Solve(*problem, result);
  } catch (const alglib::ap_error&) {
    return 1;
  } catch (...) {
    return 2;
  }
}
