"""The technique table as `volshadow techniques --json` prints it (reference/techniques/
technique_table.h): the scripts' one source for the list of techniques and their columns."""
import json
import subprocess
import sys


def techniques(volshadow):
    """The table's rows, in its order: each a dict of name, cached, map, exact and keys."""
    r = subprocess.run([volshadow, "techniques", "--json"], capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"{volshadow} techniques --json failed ({r.returncode}): {r.stderr.strip()}")
    return json.loads(r.stdout)["techniques"]


def chosen(rows, flag, error):
    """The techniques of a --techniques flag: `all` (every row, in the table's order) or a comma
    list of names, each one of the table's; `error` (a parser's error) is called on any other."""
    known = [row["name"] for row in rows]
    if flag == "all":
        return known
    picked = [t for t in flag.split(",") if t]
    for t in picked:
        if t not in known:
            error(f"--techniques: unknown technique '{t}' ({', '.join(known)})")
    return picked
