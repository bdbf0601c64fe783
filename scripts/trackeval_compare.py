#!/usr/bin/env python3
"""Times TrackEval 1.3.0 on a MOTChallenge tree and prints its HOTA/MOTA/IDF1, to compare with
`homview eval` on the same files. Usage (in a venv with numpy<1.24, scipy, trackeval==1.3.0):
    HOMVIEW_BENCH_DUMP=/tmp/evalbench cargo bench --bench eval
    python scripts/trackeval_compare.py /tmp/evalbench
"""
import os, sys, time, shutil

root = sys.argv[1]
import trackeval  # noqa: E402

work = os.path.join(root, "trackeval")
shutil.rmtree(work, ignore_errors=True)
seqs = sorted(os.listdir(os.path.join(root, "gt")))
os.makedirs(os.path.join(work, "trackers", "homview", "data"))
for s in seqs:
    shutil.copy(os.path.join(root, "res", s + ".txt"), os.path.join(work, "trackers", "homview", "data", s + ".txt"))
seqmap = os.path.join(work, "seqmap.txt")
with open(seqmap, "w") as f:
    f.write("name\n" + "".join(s + "\n" for s in seqs))
cfg = trackeval.Evaluator.get_default_eval_config()
cfg.update({"USE_PARALLEL": False, "PRINT_RESULTS": False, "PRINT_CONFIG": False, "TIME_PROGRESS": False,
            "OUTPUT_SUMMARY": False, "OUTPUT_DETAILED": False, "PLOT_CURVES": False})
ds = trackeval.datasets.MotChallenge2DBox.get_default_dataset_config()
ds.update({"GT_FOLDER": os.path.join(root, "gt"), "TRACKERS_FOLDER": os.path.join(work, "trackers"),
           "SEQMAP_FILE": seqmap, "BENCHMARK": "MOT15", "SKIP_SPLIT_FOL": True, "TRACKERS_TO_EVAL": ["homview"],
           "PRINT_CONFIG": False})
metrics = [trackeval.metrics.HOTA(), trackeval.metrics.CLEAR({"PRINT_CONFIG": False}), trackeval.metrics.Identity({"PRINT_CONFIG": False})]
t = time.time()
res, _ = trackeval.Evaluator(cfg).evaluate([trackeval.datasets.MotChallenge2DBox(ds)], metrics)
dt = time.time() - t
r = res["MotChallenge2DBox"]["homview"]["COMBINED_SEQ"]["pedestrian"]
print("TrackEval %.2f s: HOTA %.6f MOTA %.6f IDF1 %.6f IDSW %d" % (
    dt, r["HOTA"]["HOTA"].mean(), r["CLEAR"]["MOTA"], r["Identity"]["IDF1"], r["CLEAR"]["IDSW"]))
