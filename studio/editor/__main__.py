"""Run the editor alone, until ``ixi-studio serve`` hosts it: ``python -m studio.editor``."""

from __future__ import annotations

import argparse
import signal
import threading
from pathlib import Path

from studio.editor.app import Editor
from studio.service import Studio


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--library", type=Path, default=Path("trajectories"), help="motion folder")
    parser.add_argument("--host", default="127.0.0.1")
    parser.add_argument("--port", type=int, default=8080)
    parser.add_argument("--motion", help="the motion the first tab opens")
    args = parser.parse_args()
    editor = Editor(Studio(args.library), host=args.host, port=args.port, motion=args.motion)
    editor.start()
    print(f"IXI Motion Studio editor: {editor.url}  (library {args.library}; Ctrl-C stops)")
    done = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: done.set())
    try:
        done.wait()
    except KeyboardInterrupt:
        pass
    finally:
        editor.stop()


if __name__ == "__main__":
    main()
