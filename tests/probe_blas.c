/* Probe used by the Makefile: does this machine have CBLAS (libopenblas-dev)? */
#include <cblas.h>
int main(void) { return (int)cblas_ddot(0, 0, 1, 0, 1); }
