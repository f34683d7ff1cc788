"""The pipeline: the online core, and running it over a video or a pose table into outputs.

* :mod:`~withme.pipeline.online`: one frame's head poses -> persons -> focus -> with-me-ness;
* :mod:`~withme.pipeline.track`: the core over a frame source (``withme track``);
* :mod:`~withme.pipeline.attend`: the core over a table of head poses (``withme attend``);
* :mod:`~withme.pipeline.outputs`: what consumes the core's frames (the session folder,
  JSON lines, the annotated video, a window);
* :mod:`~withme.pipeline.draw`: the annotated frame;
* :mod:`~withme.pipeline.analyze`: the study analysis, session folders -> tables and report
  (``withme analyze``);
* :mod:`~withme.pipeline.agree`: two manual codings compared from their files
  (``withme agree``);
* :mod:`~withme.pipeline.evaluate_focus`: a focus table against a manual coding, from
  their files (``withme evaluate-focus``).
"""
