"""The study in a browser: the live view of a run and the review of a recorded session.

* :mod:`withme.web.safety`: the address to serve on, the access token, the session files a
  page may read (nothing outside the folder);
* :mod:`withme.web.server`: a Starlette app on uvicorn in a background thread of the run;
* :mod:`withme.web.livestate`: the :class:`~withme.pipeline.outputs.FrameSink` that keeps the latest
  frame and each person's state for the pages, never making the pipeline wait;
* :mod:`withme.web.liveapp`: the live page's routes (image stream, state events, phases);
* :mod:`withme.web.review`: a recorded session on one time line, served or as one file.

The pages (HTML, JavaScript, CSS) are package data in ``withme/web/static``: nothing is
loaded from elsewhere. Needs the ``live`` extra (``pip install withme[live]``).
"""
