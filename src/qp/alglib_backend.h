// The C interface between AlglibQpSolver (qp/alglib_qp.cc, in libortholab)
// and the ALGLIB backend module libortholab_alglib.so
// (qp/alglib_backend.cc), which alone links ALGLIB and is loaded with
// dlopen when a solver named "alglib" is made: the shipped library does
// not link ALGLIB, and no C++ type crosses the boundary.
#pragma once

// Bumped whenever a struct below changes; the module's entry point carries
// it in its name, so a stale module is not found rather than misread.
#define ORTHOLAB_ALGLIB_BACKEND_ABI 1
#define ORTHOLAB_ALGLIB_ENTRY "ortholab_alglib_solve_v1"
#define ORTHOLAB_ALGLIB_MODULE "libortholab_alglib.so"

extern "C" {

// A sparse matrix as (row, col, value) triplets, in the order ALGLIB
// receives them.
struct OrtholabAlglibSparse {
  int nnz;
  const int *row, *col;
  const double* val;
};

// min 1/2 z'Hz + c'z  s.t.  bndl <= z <= bndu,  al <= A z <= au, with H's
// upper triangle. Sizes: c, bndl, bndu n; al, au max(m, 1).
struct OrtholabAlglibProblem {
  int n, m;
  OrtholabAlglibSparse H;
  const double* c;
  const double *bndl, *bndu;
  OrtholabAlglibSparse A;
  const double *al, *au;
  int dense_ipm;     // 0: minqpsetalgosparseipm, 1: minqpsetalgodenseipm
  double tolerance;  // the IPM's stopping tolerance
};

// Filled by the backend. z and lagbc hold n values, laglc max(m, 1).
struct OrtholabAlglibResult {
  double* z;
  double* lagbc;
  double* laglc;
  int termination;  // minqpreport.terminationtype
  int iterations;   // minqpreport.inneriterationscount
  int have_lag;     // 1 when lagbc and laglc were filled
};

// 0: solved (see termination); 1: ALGLIB raised ap_error (a non-convex
// cost and the like); 2: another failure (out of memory, wrong sizes).
typedef int (*OrtholabAlglibSolve)(const OrtholabAlglibProblem* problem,
                                   OrtholabAlglibResult* result);

}  // extern "C"
