/*
 * Tracks a sequence frame by frame through HomView's C API and prints MOTChallenge rows: the
 * same bytes `homview track SEQ --online` writes.
 *
 *   cc examples/c/track_seq.c -Iinclude -Ltarget/release -lhomview -Wl,-rpath,$PWD/target/release
 *   ./a.out FRAMES_DIR DET.txt WIDTH HEIGHT FPS [cpu|gpu|auto] > rows.txt
 *
 * FRAMES_DIR holds 000001.ppm, 000002.ppm, ... (binary PPM, 8-bit RGB); DET.txt is a
 * MOTChallenge detections file (frame,id,left,top,width,height,score,class,...). The mean time
 * per frame in hv_tracker_step goes to stderr.
 */
/* clock_gettime and CLOCK_MONOTONIC are POSIX, not C11: ask for them before any header. */
#define _POSIX_C_SOURCE 199309L
#include "seq_io.h"

int main(int argc, char **argv) {
  if (argc < 6) {
    fprintf(stderr, "usage: %s FRAMES_DIR DET.txt WIDTH HEIGHT FPS [backend]\n", argv[0]);
    return 2;
  }
  Sequence s = {argv[1], argv[2], atoi(argv[3]), atoi(argv[4]), atof(argv[5]), stdout, 0, 0};
  HvEngine *engine = NULL;
  if (check(hv_engine_open(argc > 6 ? argv[6] : "auto", NULL, &engine), "hv_engine_open"))
    return 1;
  int rc = track_sequence(engine, &s);
  fprintf(stderr, "%.3f ms a frame in hv_tracker_step\n", s.step_ms);
  hv_engine_free(engine);
  return rc;
}
