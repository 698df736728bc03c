"""The control console: the facility live in real time, watched and flown from a browser.

Three parts, each in its own module (docs/console.md has the picture and the protocol):

* :mod:`dualdome.console.facility` — the facility process: flies the scenario at real time ×
  speed in a separate OS process, writes the run's log and publishes the latest frame in shared
  memory; the web server never runs simulation code, so its work never delays a frame.
* :mod:`dualdome.console.server` — the web server (FastAPI on uvicorn): the page, ``/api/status``
  and the websocket ``/ws`` that streams frames at 30 Hz or more and carries the operator's
  commands and the pilots' stick input.
* :mod:`dualdome.console.messages` — the messages a page may send, validated (pydantic) before
  anything acts on them; anything else is refused with an error message and counted.
* ``static/`` — the page itself (HTML, JavaScript, CSS and a vendored uPlot), served by the package.
"""
