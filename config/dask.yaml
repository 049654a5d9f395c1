# Dask settings of the embedded LocalCluster that `suspension study` and the experiment's tune
# stage start when no --scheduler is given. Checked by suspension_sim/app/dask_config.py: each
# key must be a setting Dask knows, with a value of its type; a bad one is refused naming this
# file and the key. A cluster given with --scheduler keeps its own configuration.
#
# Why: each task is seconds of numpy work, so Dask's background diagnostics are pure
# overhead, and on a small machine they run on the cores the workers need. The study section
# of docs/benchmarks.md has the idle cluster's CPU under Dask's defaults and under this file,
# and the study's 1- and 2-worker times beside the same tasks on plain processes.

# The workers' statistical profiler samples every thread's stack every 10 ms: it holds the
# GIL the task needs. Off (the dashboard's profile page is empty).
distributed.worker.profile.enabled: false
# Event-loop blocking check of every process (default 20 ms): a tick per second still warns
# about a loop blocked for seconds.
distributed.admin.tick.interval: 1s
# CPU and memory sampling of every process for the dashboard (default 500 ms).
distributed.admin.system-monitor.interval: 5s
# Worker memory-limit check (default 100 ms); a study task holds a few MB.
distributed.worker.memory.monitor-interval: 1s
# Work stealing moves queued tasks between workers; with one thread per worker and the
# scheduler's own queueing (tasks are handed out as workers free up) there is nothing to
# steal, only its 100 ms balancing pass.
distributed.scheduler.work-stealing: false
# Tasks a worker thread is given ahead (default 1.1, which rounds up to 2 for a one-thread
# worker): 1 hands out the next task only when one finishes, so the last tasks go to
# whichever worker is free rather than queue behind a busy one (a task is seconds long; the
# round trip, milliseconds).
distributed.scheduler.worker-saturation: 1.0
