/* Under qemu with semihosting: run the embedded scene and print what the host build prints. */
#include <stdio.h>
int elastori_m4_run(void);
extern volatile float elastori_m4_checksum;
extern volatile unsigned elastori_m4_bytes;
int main(void) {
    int r = elastori_m4_run();
    printf("embedded scene on the host: status %d, %u bytes of model memory, checksum %.6f\n", r, elastori_m4_bytes, (double)elastori_m4_checksum);
    return r;
}
