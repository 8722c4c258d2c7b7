"""Write the JSON Schema of motion files (ixi-motion/2) from the pydantic model in studio.

Run from the repository root after changing `studio.motion_file.MotionModel`:
``.venv/bin/python scripts/write_motion_schema.py [--out PATH] [--check]``. The test suite fails
while docs/ixi-motion-2.schema.json differs from what this writes. (docs/ixi-motion-1.schema.json
is the first format's schema, kept as it was: the studio still reads those files.)
"""

import argparse
import json
import sys
from pathlib import Path

from studio.motion_file import motion_json_schema

DEFAULT_OUT = Path(__file__).resolve().parent.parent / "docs" / "ixi-motion-2.schema.json"


def schema_text() -> str:
    """The schema file's text: JSON with indent 2 and a trailing newline."""
    return json.dumps(motion_json_schema(), indent=2, ensure_ascii=False) + "\n"


def main(out: Path = DEFAULT_OUT, check: bool = False) -> None:
    """Write the schema to ``out``; with ``check``, only compare and exit 1 if it is stale."""
    text = schema_text()
    if check:
        current = out.read_text("utf-8") if out.exists() else None
        if current != text:
            sys.exit(f"{out} is stale: run .venv/bin/python scripts/write_motion_schema.py")
        print(f"{out} is up to date")
        return
    out.write_text(text, "utf-8")
    print(f"wrote {out}")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help="where to write the schema")
    parser.add_argument("--check", action="store_true", help="fail if the file is stale")
    args = parser.parse_args()
    main(args.out, args.check)
