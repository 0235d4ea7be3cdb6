"""Write the JSON Schema of metrics.json to docs/metrics.schema.json (run after a schema change).

Usage::

    python tools/metrics_schema.py
"""

import json
from pathlib import Path

from quadswarm.metrics import metrics_json_schema

TARGET = Path(__file__).resolve().parents[1] / "docs" / "metrics.schema.json"

if __name__ == "__main__":
    TARGET.write_text(json.dumps(metrics_json_schema(), indent=2, ensure_ascii=False) + "\n")
    print(f"wrote {TARGET}")
