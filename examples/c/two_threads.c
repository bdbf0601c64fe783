/*
 * Two trackers on one engine, each on a thread of its own, each tracking its own sequence at
 * the same time: every tracker's rows are those it gives alone.
 *
 *   cc examples/c/two_threads.c -Iinclude -Ltarget/release -lhomview -lpthread \
 *      -Wl,-rpath,$PWD/target/release
 *   ./a.out FRAMES_A DET_A OUT_A FRAMES_B DET_B OUT_B WIDTH HEIGHT FPS [backend]
 */
/* clock_gettime and CLOCK_MONOTONIC are POSIX, not C11: ask for them before any header. */
#define _POSIX_C_SOURCE 199309L
#include <pthread.h>

#include "seq_io.h"

typedef struct {
  const HvEngine *engine;
  Sequence seq;
} Job;

static void *run(void *arg) {
  Job *j = arg;
  track_sequence(j->engine, &j->seq);
  return NULL;
}

int main(int argc, char **argv) {
  if (argc < 10) {
    fprintf(stderr, "usage: %s FRAMES_A DET_A OUT_A FRAMES_B DET_B OUT_B W H FPS [backend]\n",
            argv[0]);
    return 2;
  }
  HvEngine *engine = NULL;
  if (check(hv_engine_open(argc > 10 ? argv[10] : "auto", NULL, &engine), "hv_engine_open"))
    return 1;
  int w = atoi(argv[7]), h = atoi(argv[8]);
  double fps = atof(argv[9]);
  Job jobs[2];
  for (int k = 0; k < 2; k++) {
    FILE *out = fopen(argv[3 + 3 * k], "w");
    if (!out) {
      fprintf(stderr, "%s: cannot create\n", argv[3 + 3 * k]);
      return 1;
    }
    jobs[k] = (Job){engine, {argv[1 + 3 * k], argv[2 + 3 * k], w, h, fps, out, 0, 0}};
  }
  pthread_t threads[2];
  for (int k = 0; k < 2; k++) pthread_create(&threads[k], NULL, run, &jobs[k]);
  int rc = 0;
  for (int k = 0; k < 2; k++) {
    pthread_join(threads[k], NULL);
    fclose(jobs[k].seq.out);
    rc |= jobs[k].seq.status;
  }
  /* The engine is freed last here, but a tracker keeps the device alive either way. */
  hv_engine_free(engine);
  return rc;
}
