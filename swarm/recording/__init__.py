"""What a recording shows, written with the rerun SDK's public API. The core never imports rerun and agents never
load it; one recorder process (``swarm record``) logs a whole run, and ``swarm bench --record`` a bench.

``entities`` names every entity path (the tree is in its docstring), ``blueprint`` lays the views out, ``stream``
opens the file (and a live viewer), ``run_recording`` logs a run from its protocol messages, ``bench_recording`` a
bench.
Timelines: ``tick`` (sequence) and ``sim_time`` (duration, seconds).
"""
