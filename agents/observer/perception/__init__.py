"""Observer perception: RGB-D frames to point clouds, the pointing gesture, the pointed object,
and colour models of objects (paper Secs. V-A, VI-B-2).

Pure library code: no bus, no simulator. Frames come in decoded (see `frames`), time and
randomness are passed in. The observer node and the calibration experiment call
`pipeline.observe_gesture` and `pipeline.find_object_by_models`; the pieces are usable alone.
"""
