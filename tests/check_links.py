#!/usr/bin/env python3
"""Checks that every relative link and every anchor in the repository's Markdown resolves.

Every tracked .md file is read; each inline link or image ([text](target), ![alt](target)) and
each reference definition ([name]: target) outside code is checked: a relative target must name
a tracked file or a folder holding one, inside the repository, and an anchor (#...) must match a
heading of the target Markdown file as GitHub spells it (lower case, punctuation dropped, spaces
as hyphens, a repeat suffixed -1, -2, ...) or an explicit <a id="...">. Links with a scheme
(https:, mailto:) are not followed. Usage: check_links.py [REPO] | --self-test; prints each
broken link as file:line and exits 1 when there is one.
"""
import pathlib
import re
import shutil
import subprocess
import sys
import tempfile
import unicodedata
import urllib.parse

FENCE = re.compile(r"^\s{0,3}(```|~~~)")
ATX_HEADING = re.compile(r"^\s{0,3}(#{1,6})\s+(.*?)(?:\s+#+)?\s*$")
SETEXT_UNDERLINE = re.compile(r"^\s{0,3}(=+|-+)\s*$")
INLINE_CODE = re.compile(r"(`+)(.+?)\1")
# Inline code within one paragraph: it may wrap but never spans a blank line.
PARAGRAPH_CODE = re.compile(r"(`+)(?:(?!\n[ \t]*\n).)+?\1", re.DOTALL)
INLINE_LINK = re.compile(r"!?\[((?:[^\[\]]|\[[^\]]*\])*)\]\(\s*(<[^>]*>|[^)\s]*)(?:\s+\"[^\"]*\")?\s*\)")
REFERENCE_DEFINITION = re.compile(r"^\s{0,3}\[[^\]]+\]:\s*(<[^>]*>|\S+)")
HTML_ID = re.compile(r"<a\s[^>]*\b(?:id|name)\s*=\s*\"([^\"]+)\"", re.IGNORECASE)
HTML_TAG = re.compile(r"<[^>]+>")
SCHEME = re.compile(r"^[A-Za-z][A-Za-z0-9+.-]*:")


def tracked_files(root):
    """The repository's tracked files (git), or every file outside hidden folders without git."""
    try:
        out = subprocess.run(["git", "-C", str(root), "ls-files", "-z"], capture_output=True,
                             check=True).stdout
        return {p for p in out.decode().split("\0") if p}
    except (OSError, subprocess.CalledProcessError):
        files = set()
        for path in root.rglob("*"):
            rel = path.relative_to(root)
            if path.is_file() and not any(part.startswith(".") for part in rel.parts):
                files.add(rel.as_posix())
        return files


def without_fences(text):
    """The text's lines, each line of fenced code (its fences included) emptied."""
    lines = []
    in_fence = None
    for line in text.splitlines():
        fence = FENCE.match(line)
        if fence and in_fence is None:
            in_fence = fence.group(1)
        elif fence and fence.group(1) == in_fence:
            in_fence = None
        elif in_fence is None:
            lines.append(line)
            continue
        lines.append("")
    return lines


def prose(text):
    """The text with fenced code emptied and inline code blanked, line breaks kept in place."""
    blank = lambda m: re.sub(r"[^\n]", " ", m.group(0))
    return PARAGRAPH_CODE.sub(blank, "\n".join(without_fences(text)))


def heading_text(markdown):
    """A heading's text as GitHub renders it: code kept, link and image targets and tags dropped."""
    text = INLINE_CODE.sub(lambda m: m.group(2), markdown)
    text = re.sub(r"!?\[([^\]]*)\]\([^)]*\)", r"\1", text)
    return HTML_TAG.sub("", text)


def slug(text):
    """GitHub's anchor of a heading: letters, digits, '_', '-' and spaces kept, spaces as '-'."""
    kept = (c for c in text.lower()
            if c.isalnum() or c in " -" or unicodedata.category(c) in ("Pc", "Mn", "Mc"))
    return "".join(kept).replace(" ", "-")


def anchors(text):
    """Every anchor a Markdown file defines: its headings' slugs and its explicit ids."""
    found = set()
    seen = {}
    previous = ""
    for line in without_fences(text):
        found.update(HTML_ID.findall(line))
        heading = ATX_HEADING.match(line)
        title = heading.group(2) if heading else None
        if title is None and previous.strip() and SETEXT_UNDERLINE.match(line) \
                and not re.match(r"^\s*([-*+>|]|\d+\.)", previous):
            title = previous.strip()
        if title is not None:
            base = slug(heading_text(title))
            count = seen.get(base, 0)
            seen[base] = count + 1
            found.add(base if count == 0 else f"{base}-{count}")
        previous = "" if title is not None else line
    return found


def links(text):
    """(line number, target) of every inline link, image and reference definition in prose."""
    body = prose(text)
    for m in INLINE_LINK.finditer(body):
        yield body.count("\n", 0, m.start()) + 1, m.group(2).strip("<>")
    for n, line in enumerate(body.split("\n"), 1):
        definition = REFERENCE_DEFINITION.match(line)
        if definition:
            yield n, definition.group(1).strip("<>")


def repository_path(source, path):
    """The repository-relative path a link from file `source` names, None if it leaves the tree."""
    parts = []
    for part in (pathlib.PurePosixPath(source).parent / path).parts:
        if part == "..":
            if not parts:
                return None
            parts.pop()
        elif part != ".":
            parts.append(part)
    return "/".join(parts)


class Tree:
    """A repository's tracked files and folders, and the anchors of its Markdown files."""

    def __init__(self, root):
        self.root = root
        self.files = tracked_files(root)
        self.folders = {p.as_posix() for f in self.files for p in pathlib.PurePosixPath(f).parents}
        self._anchors = {}

    def exists(self, rel):
        return rel in self.files or rel in self.folders

    def anchors(self, rel):
        if rel not in self._anchors:
            self._anchors[rel] = anchors((self.root / rel).read_text(encoding="utf-8"))
        return self._anchors[rel]


def link_problem(tree, md, target):
    """What is wrong with the link `target` in file `md`, or None when it resolves."""
    path, _, fragment = target.partition("#")
    rel = md
    if path:
        rel = repository_path(md, urllib.parse.unquote(path))
        if rel is None:
            return "leaves the repository"
        if not tree.exists(rel):
            return "no such tracked file or folder"
    if fragment and rel.endswith(".md") and urllib.parse.unquote(fragment) not in tree.anchors(rel):
        return f"no heading or id '{fragment}' in {rel}"
    return None


def check(root):
    """Every broken link of every tracked Markdown file under root, as 'file:line: problem'."""
    tree = Tree(root)
    problems = []
    for md in sorted(f for f in tree.files if f.endswith(".md")):
        for n, target in links((root / md).read_text(encoding="utf-8")):
            if not target or SCHEME.match(target):
                continue
            problem = link_problem(tree, md, target)
            if problem:
                problems.append(f"{md}:{n}: {target}: {problem}")
    return problems


def copy_for_test(root, copy):
    """The tracked tree under copy: the Markdown files as they are, every other file empty."""
    for rel in tracked_files(root):
        target = copy / rel
        target.parent.mkdir(parents=True, exist_ok=True)
        if rel.endswith(".md"):
            shutil.copyfile(root / rel, target)
        else:
            target.touch()  # only its existence is read


def self_test(root):
    """The check finds a planted broken link and a planted broken anchor in a copy of the tree,
    and nothing in a planted code block."""
    with tempfile.TemporaryDirectory() as tmp:
        copy = pathlib.Path(tmp)
        copy_for_test(root, copy)
        before = set(check(copy))
        readme = copy / "README.md"
        lines = readme.read_text(encoding="utf-8").splitlines()
        planted = [
            "[a missing file](no/such/file.md)",
            "[a missing anchor](README.md#no-such-heading)",
            "```sh",
            "",  # a blank line: only the fence, not an inline code span, covers what follows
            "[inside code, not a link](no/such/code.md)",
            "```",
        ]
        readme.write_text("\n".join(lines + [""] + planted) + "\n", encoding="utf-8")
        first = len(lines) + 2
        found = set(check(copy)) - before
        expected = {f"README.md:{first}: no/such/file.md: no such tracked file or folder",
                    f"README.md:{first + 1}: README.md#no-such-heading: no heading or id "
                    f"'no-such-heading' in README.md"}
        if found != expected:
            return f"expected exactly {sorted(expected)}, found {sorted(found)}"
    return None


def main():
    if sys.argv[1:] == ["--self-test"]:
        failure = self_test(pathlib.Path(__file__).resolve().parent.parent)
        print(f"link check self-test: {failure or 'planted faults caught'}")
        return 1 if failure else 0
    root = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else pathlib.Path(__file__).parent.parent)
    problems = check(root.resolve())
    for p in problems:
        print(p)
    print(f"document links: {len(problems)} broken")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
