// SuiteSparseQR's min2norm is a C++ template without a C entry point in SuiteSparse 5; this is one.
#include <SuiteSparseQR.hpp>
extern "C" cholmod_dense *peer_spqr_min2norm(cholmod_sparse *A, cholmod_dense *B, cholmod_common *cc) {
    return SuiteSparseQR_min2norm<double>(SPQR_ORDERING_DEFAULT, SPQR_DEFAULT_TOL, A, B, cc);
}
