/*
 * What the two C examples share: reading a sequence's frames (binary PPM) and MOTChallenge
 * detections, tracking them through HomView's C API, and writing the rows as HomView writes
 * them (two decimals, trailing zeros dropped).
 */
#ifndef HOMVIEW_EXAMPLE_SEQ_IO_H
#define HOMVIEW_EXAMPLE_SEQ_IO_H

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "homview.h"

/* Reads a binary PPM of width x height; returns its pixels (malloc'ed) or NULL. */
static unsigned char *read_ppm(const char *path, int width, int height) {
  FILE *f = fopen(path, "rb");
  if (!f) return NULL;
  int w, h, max;
  if (fscanf(f, "P6 %d %d %d", &w, &h, &max) != 3 || w != width || h != height || max != 255) {
    fclose(f);
    return NULL;
  }
  fgetc(f); /* the one whitespace after the header */
  size_t bytes = (size_t)width * height * 3;
  unsigned char *px = malloc(bytes);
  if (px && fread(px, 1, bytes, f) != bytes) {
    free(px);
    px = NULL;
  }
  fclose(f);
  return px;
}

/* Two decimals without trailing zeros, "-0" as "0": HomView's number format. */
static void put_num(FILE *out, double x) {
  char s[64];
  snprintf(s, sizeof s, "%.2f", x);
  size_t n = strlen(s);
  while (n > 0 && s[n - 1] == '0') s[--n] = 0;
  if (n > 0 && s[n - 1] == '.') s[--n] = 0;
  if (strcmp(s, "-0") == 0) strcpy(s, "0");
  fputs(s, out);
}

static int check(HvStatus st, const char *what) {
  if (st != HV_OK) {
    fprintf(stderr, "%s: status %d: %s\n", what, (int)st, hv_last_error());
    return 1;
  }
  return 0;
}

/* One sequence to track. */
typedef struct {
  const char *frames_dir; /* 000001.ppm, 000002.ppm, ... */
  const char *det_path;   /* MOTChallenge detections */
  int width, height;
  double fps;
  FILE *out;              /* where the rows go */
  double step_ms;         /* out: mean time per frame in hv_tracker_step */
  int status;             /* out: 0 when every frame was tracked */
} Sequence;

/* Tracks every frame of `s` with a new tracker on `engine`, writing the rows to s->out. */
static int track_sequence(const HvEngine *engine, Sequence *s) {
  FILE *df = fopen(s->det_path, "r");
  if (!df) {
    fprintf(stderr, "%s: cannot open\n", s->det_path);
    return s->status = 1;
  }
  size_t cap = 1024, n = 0;
  HvDetection *dets = malloc(cap * sizeof *dets);
  int *det_frame = malloc(cap * sizeof *det_frame);
  char line[512];
  int frames = 0;
  while (fgets(line, sizeof line, df)) {
    int frame, id, cls = 0;
    double l, t, w, h;
    float score;
    if (sscanf(line, "%d,%d,%lf,%lf,%lf,%lf,%f,%d", &frame, &id, &l, &t, &w, &h, &score, &cls) < 7)
      continue;
    if (n == cap) {
      cap *= 2;
      dets = realloc(dets, cap * sizeof *dets);
      det_frame = realloc(det_frame, cap * sizeof *det_frame);
    }
    dets[n] = (HvDetection){l, t, w, h, score, cls};
    det_frame[n++] = frame;
    if (frame > frames) frames = frame;
  }
  fclose(df);
  HvTracker *tracker = NULL;
  if (check(hv_tracker_new(engine, s->width, s->height, s->fps, NULL, 0, &tracker),
            "hv_tracker_new"))
    return s->status = 1;
  size_t rows_cap = 16;
  HvTrack *rows = malloc(rows_cap * sizeof *rows);
  double step_s = 0;
  size_t d = 0;
  s->status = 0;
  for (int f = 1; f <= frames && !s->status; f++) {
    char path[4096];
    snprintf(path, sizeof path, "%s/%06d.ppm", s->frames_dir, f);
    unsigned char *px = read_ppm(path, s->width, s->height);
    if (!px) {
      fprintf(stderr, "%s: not a %dx%d binary PPM\n", path, s->width, s->height);
      s->status = 1;
      break;
    }
    size_t first = d;
    while (d < n && det_frame[d] == f) d++;
    size_t decided = 0;
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    HvStatus st = hv_tracker_step(tracker, px, (size_t)s->width * 3, HV_RGB, dets + first,
                                  d - first, &decided);
    clock_gettime(CLOCK_MONOTONIC, &t1);
    step_s += (t1.tv_sec - t0.tv_sec) + 1e-9 * (t1.tv_nsec - t0.tv_nsec);
    free(px);
    if (check(st, "hv_tracker_step")) {
      s->status = 1;
      break;
    }
    size_t written = 0;
    st = hv_tracker_rows(tracker, rows, rows_cap, &written);
    if (st == HV_ERROR_BUFFER_TOO_SMALL) {
      /* The call said how many: make room and ask again. */
      rows_cap = written;
      rows = realloc(rows, rows_cap * sizeof *rows);
      st = hv_tracker_rows(tracker, rows, rows_cap, &written);
    }
    if (check(st, "hv_tracker_rows")) {
      s->status = 1;
      break;
    }
    for (size_t k = 0; k < written; k++) {
      fprintf(s->out, "%u,%u,", rows[k].frame, rows[k].id);
      put_num(s->out, rows[k].left);
      fputc(',', s->out);
      put_num(s->out, rows[k].top);
      fputc(',', s->out);
      put_num(s->out, rows[k].width);
      fputc(',', s->out);
      put_num(s->out, rows[k].height);
      fputc(',', s->out);
      put_num(s->out, rows[k].score);
      fputs(",-1,-1,-1\n", s->out);
    }
  }
  s->step_ms = frames ? 1e3 * step_s / frames : 0.0;
  hv_tracker_free(tracker);
  free(rows);
  free(dets);
  free(det_frame);
  return s->status;
}

#endif
