"""The rosbags typestore of gmam_msgs_py (gmam_msgs_py.typestore), built from the .msg text."""
import json
import sys
from pathlib import Path

import pytest


def test_typestore_hashes_match_rosidl():
    """The typestore is built from the same .msg text: its RIHS01 hashes equal rosidl's."""
    from gmam_msgs_py.typestore import typestore
    share = Path(sys.prefix) / "share" / "gmam_msgs"
    if not share.is_dir():
        pytest.skip("gmam_msgs is not built into this environment")
    ts = typestore()
    checked = 0
    for js in list((share / "msg").glob("*.json")) + list((share / "srv").glob("*.json")):
        for entry in json.loads(js.read_text()).get("type_hashes", []):
            name = entry["type_name"]
            if name.startswith("gmam_msgs/") and name in ts.types:
                assert ts.hash_rihs01(name) == entry["hash_string"], name
                checked += 1
    assert checked >= 14
