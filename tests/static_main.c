/* Links two ELASTORI_STATIC copies of the library and checks they compute the same thing. */
#include <stdio.h>
double static_a(void);
double static_b(void);
int main(void) {
    double a = static_a(), b = static_b();
    printf("static build: two private copies, |R|^2 = %.17g and %.17g\n", a, b);
    return a > 0 && a == b ? 0 : 1;
}
