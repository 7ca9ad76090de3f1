"""Reads Rerun recordings with the official tools (rerun-sdk 0.36.3) and reports what they
hold, so that tests check the files with an independent reader, not only with our own code.

Usage: python3 check_rrd.py FILE.rrd [FILE.rrd ...]
Prints one JSON object per file: path, recording_id, application_id, entities (path -> rows),
static (the static entity paths), timelines (path -> timeline names), text: the text-log
messages of `planner/events` (for the replan and local-minimum checks), and transforms: the
static Transform3D quaternion of each entity that has one (path -> [x, y, z, w]).
Exit 1 if a file cannot be read.
"""

import json
import sys

import rerun.experimental as rx


def describe(path: str) -> dict:
    reader = rx.RrdReader(path)
    recordings = reader.recordings
    recordings = recordings() if callable(recordings) else recordings
    try:
        store = reader.store()
        chunks = store.stream().collect().stream()
        complete = True
    except Exception:
        # No footer (the writer was killed): read what was written, chunk by chunk.
        chunks = reader.stream().collect().stream()
        complete = False
    entities, static_rows, static, timelines, texts, transforms = {}, {}, [], {}, [], {}
    # Rows are counted chunk by chunk (the batcher may merge many log calls into one chunk).
    for chunk in chunks:
        path_ = str(chunk.entity_path)
        entities[path_] = entities.get(path_, 0) + chunk.num_rows
        if chunk.is_static:
            static_rows[path_] = static_rows.get(path_, 0) + chunk.num_rows
            if path_ not in static:
                static.append(path_)
            batch = chunk.to_record_batch()
            for name in batch.schema.names:
                if name.endswith("Transform3D:quaternion"):
                    for cell in batch.column(name).to_pylist():
                        if cell:
                            q = cell[0] if isinstance(cell[0], (list, tuple)) else cell
                            transforms[path_] = [float(v) for v in q]
        names = sorted(set(timelines.get(path_, [])) | set(chunk.timeline_names))
        timelines[path_] = names
        if path_ == "/planner/events":
            batch = chunk.to_record_batch()
            for name in batch.schema.names:
                if name.endswith("TextLog:text"):
                    for cell in batch.column(name).to_pylist():
                        texts.extend(cell if isinstance(cell, list) else [cell])
    entry = recordings[0] if recordings else None
    return {
        "path": path,
        "recording_id": getattr(entry, "recording_id", None),
        "application_id": getattr(entry, "application_id", None),
        "entities": entities,
        "static_rows": static_rows,
        "static": static,
        "timelines": timelines,
        "text": texts,
        "transforms": transforms,
        "complete": complete,
    }


def main() -> int:
    ok = True
    for path in sys.argv[1:]:
        try:
            print(json.dumps(describe(path)))
        except Exception as e:
            ok = False
            print(json.dumps({"path": path, "error": str(e)}))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
