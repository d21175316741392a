#!/usr/bin/env python3
"""Checks that the user documents (README.md, docs/*.md, apps/studio/README.md) are true to the repository.

  python3 scripts/check-docs.py [--anamorph PATH] [--studio PATH] [--root DIR]

1. Every relative link ([text](target), ![alt](target)) resolves: the file exists, and an #anchor
   names a heading of the target Markdown file (slugs as GitHub makes them, duplicates -1, -2, ...).
2. Every repository path in backticks (a token of path characters with a '/' that has an extension
   or ends in '/') exists: relative to the repository root, the document's folder, include/,
   include/anamorph/ or src/. A token whose first folder is no folder there (vendor/ in an export, a
   placeholder D/), and what commands write (build/, out/, ../shared/, ~/: GENERATED), are skipped.
3. Every `Type::member` in backticks (Type capitalised) names identifiers that occur together in one
   source file of include/, src/, apps/ or python/.
4. With --anamorph: docs/cli.md has one section "## `anamorph CMD`" per command of `anamorph --help`,
   and the options in each section's code (`--xyz` in backticks or code blocks) are exactly the
   options of `anamorph CMD --help` (--help itself excepted). With --studio: the same between
   docs/studio.md's "## Options" section and `anamorph-studio --help`.

Prints one line per problem and exits 1 if there is any; stdlib only.
"""
import argparse
import os
import re
import subprocess
import sys

# Paths in backticks that name what a command writes or a place outside the repository.
GENERATED = ("build/", "out/", "../", "/", "~", "fuzz-findings/", "web/node_modules", "anamorph/version.h",
             "site-packages/")
SOURCE_DIRS = ("include", "src", "apps", "python")
SOURCE_EXTS = (".h", ".hpp", ".cpp", ".cc", ".glsl", ".py", ".pyi", ".js", ".mjs", ".cmake", ".txt")
PATH_BASES = ("", "include", "include/anamorph", "src")
# Documents that branches being merged add (linked from the README already); a link to one of them that
# does not resolve yet is reported as pending, not as a problem. Empty this once they are merged.
PENDING = ()
pending = []
# Namespaces of other libraries: their members are not looked up in the sources.
FOREIGN = ("Eigen", "CLI", "CGAL", "GL", "Spark", "THREE")

problems = []


def problem(doc, line, text):
    problems.append(f"{doc}:{line}: {text}")


def strip_fences(text):
    """Yields (line number, line, in_code_block) for each line."""
    fence = None
    for n, line in enumerate(text.split("\n"), 1):
        m = re.match(r"^\s*(```+|~~~+)", line)
        if m:
            if fence is None:
                fence = m.group(1)[:3]
                yield n, line, True
                continue
            if line.strip().startswith(fence):
                fence = None
                yield n, line, True
                continue
        yield n, line, fence is not None


def github_slug(heading):
    """The anchor GitHub gives a heading (before duplicates are numbered)."""
    text = re.sub(r"!\[([^\]]*)\]\([^)]*\)", r"\1", heading)
    text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", text)
    text = re.sub(r"<[^>]+>", "", text)
    text = text.strip().lower()
    text = re.sub(r"[^\w\- ]", "", text)  # \w is Unicode-aware, as GitHub keeps letters of any script
    return text.replace(" ", "-")


def anchors_of(path, cache={}):
    if path not in cache:
        seen = {}
        slugs = set()
        with open(path, encoding="utf-8") as f:
            text = f.read()
        for _, line, code in strip_fences(text):
            m = None if code else re.match(r"^(#{1,6})\s+(.*?)\s*#*\s*$", line)
            if not m:
                for a in re.findall(r'<a\s+(?:name|id)="([^"]+)"', line):
                    slugs.add(a)
                continue
            slug = github_slug(m.group(2))
            k = seen.get(slug, 0)
            slugs.add(slug if k == 0 else f"{slug}-{k}")
            seen[slug] = k + 1
        cache[path] = slugs
    return cache[path]


def inline_code(line):
    """The contents of `code` spans on one line (single or double backticks)."""
    return [m.group(2) for m in re.finditer(r"(`+)(.+?)\1", line)]


def check_links(root, doc, text):
    here = os.path.dirname(os.path.join(root, doc))
    for n, line, code in strip_fences(text):
        if code:
            continue
        line_nocode = re.sub(r"(`+).+?\1", "", line)
        for m in re.finditer(r"!?\[[^\]]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)", line_nocode):
            target = m.group(1)
            if re.match(r"^[a-z][a-z0-9+.-]*:", target):  # http:, https:, mailto:
                continue
            file_part, _, anchor = target.partition("#")
            path = os.path.join(here, file_part) if file_part else os.path.join(root, doc)
            if not os.path.exists(path):
                if os.path.relpath(path, root) in PENDING:
                    pending.append(f"{doc}:{n}: pending (added by a branch being merged): {target}")
                else:
                    problem(doc, n, f"link target does not exist: {target}")
                continue
            if anchor and path.endswith(".md") and anchor not in anchors_of(path):
                problem(doc, n, f"no heading for anchor #{anchor} in {os.path.relpath(path, root)}")


def check_paths(root, doc, text):
    here = os.path.relpath(os.path.dirname(os.path.join(root, doc)), root)
    bases = list(PATH_BASES) + [here]
    for n, line, code in strip_fences(text):
        if code:
            continue
        for span in inline_code(line):
            for token in span.split():
                token = token.rstrip(".,;:)")
                if "/" not in token or not re.fullmatch(r"[\w.+\-/]+", token):
                    continue
                if not (re.search(r"\.[A-Za-z]\w*$", token) or token.endswith("/")):
                    continue
                if token.startswith(GENERATED) or "//" in token:
                    continue
                # A path whose first folder is no folder of the repository (vendor/ of an export, D/ of
                # an example) names a file a command writes, not a repository path.
                top = token.split("/")[0]
                if top not in (".", "..") and not any(os.path.isdir(os.path.join(root, b, top)) for b in bases):
                    continue
                if not any(os.path.exists(os.path.join(root, b, token)) for b in bases):
                    problem(doc, n, f"path in backticks does not exist: {token}")


def source_index(root):
    index = []
    for d in SOURCE_DIRS:
        for dirpath, _, files in os.walk(os.path.join(root, d)):
            for name in files:
                if name.endswith(SOURCE_EXTS):
                    with open(os.path.join(dirpath, name), encoding="utf-8", errors="replace") as f:
                        index.append(set(re.findall(r"\w+", f.read())))
    return index


def check_members(root, doc, text, index):
    for n, line, _ in strip_fences(text):
        for span in inline_code(line):
            for m in re.finditer(r"\b([A-Z]\w*)::(~?\w+)", span):
                t, member = m.group(1), m.group(2).lstrip("~")
                if t in FOREIGN:
                    continue
                if not any(t in words and member in words for words in index):
                    problem(doc, n, f"no source file names both {t} and {member} (`{m.group(0)}`)")


def help_options(exe, args):
    out = subprocess.run([exe] + args + ["--help"], capture_output=True, text=True, timeout=60)
    if out.returncode != 0:
        raise SystemExit(f"check-docs: {exe} {' '.join(args)} --help failed: {out.stderr.strip()}")
    opts, section = set(), None
    for line in out.stdout.split("\n"):
        if re.match(r"^\S.*:\s*$", line):
            section = line.strip().rstrip(":").lower()
            continue
        m = re.match(r"^\s{1,4}((?:-\w,)?--[\w-]+(?:,\s*-?-?[\w-]+)*)", line)
        if m and section is not None and section.startswith("options"):
            opts.update(re.findall(r"--[\w-]+", m.group(1)))
    opts.discard("--help")
    return opts, out.stdout


def subcommands(exe):
    out = subprocess.run([exe, "--help"], capture_output=True, text=True, timeout=60).stdout
    cmds, in_sub = [], False
    for line in out.split("\n"):
        if re.match(r"^Subcommands:", line):
            in_sub = True
            continue
        if in_sub:
            m = re.match(r"^\s+([a-z][\w-]*)\s", line + " ")
            if m:
                cmds.append(m.group(1))
            elif line.strip() and not line.startswith(" "):
                in_sub = False
    return cmds


def sections(text, pattern):
    """{name: (first line number, [(line number, line, in_code)])} for the level-2 headings matching."""
    result, current = {}, None
    for n, line, code in strip_fences(text):
        if not code and line.startswith("## "):
            m = re.match(pattern, line[3:].strip())
            current = m.group(1) if m else None
            if current is not None:
                result[current] = (n, [])
            continue
        if not code and line.startswith("# "):
            current = None
        if current is not None:
            result[current][1].append((n, line, code))
    return result


def documented_options(lines):
    opts = {}
    for n, line, code in lines:
        spans = [line] if code else inline_code(line)
        for span in spans:
            for o in re.findall(r"(?<![\w-])--[a-z][\w-]*", span):
                opts.setdefault(o, n)
    opts.pop("--help", None)
    return opts


def compare_options(doc, where, first_line, documented, actual):
    for o in sorted(set(documented) - actual):
        problem(doc, documented[o], f"{where}: {o} is not an option of its --help")
    for o in sorted(actual - set(documented)):
        problem(doc, first_line, f"{where}: option {o} of its --help is not documented")


def check_cli(root, exe):
    doc = "docs/cli.md"
    with open(os.path.join(root, doc), encoding="utf-8") as f:
        text = f.read()
    secs = sections(text, r"^`anamorph ([a-z][\w-]*)`")
    cmds = subcommands(exe)
    if not cmds:
        problem(doc, 1, f"`{exe} --help` lists no subcommands")
    for c in cmds:
        if c not in secs:
            problem(doc, 1, f"command {c} has no section \"## `anamorph {c}`\"")
    for c, (first, lines) in secs.items():
        if c not in cmds:
            problem(doc, first, f"section for {c}, which is not a command of `anamorph --help`")
            continue
        actual, _ = help_options(exe, [c])
        compare_options(doc, f"anamorph {c}", first, documented_options(lines), actual)


def check_studio(root, exe):
    doc = "docs/studio.md"
    with open(os.path.join(root, doc), encoding="utf-8") as f:
        text = f.read()
    secs = sections(text, r"^(Options)$")
    if "Options" not in secs:
        problem(doc, 1, "no section \"## Options\"")
        return
    first, lines = secs["Options"]
    actual, _ = help_options(exe, [])
    compare_options(doc, "anamorph-studio", first, documented_options(lines), actual)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--root", default=os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    ap.add_argument("--anamorph", help="the built `anamorph` program (checks docs/cli.md against --help)")
    ap.add_argument("--studio", help="the built `anamorph-studio` (checks docs/studio.md's options)")
    a = ap.parse_args()
    root = os.path.abspath(a.root)
    docs = ["README.md", "apps/studio/README.md"] + sorted(
        os.path.join("docs", f) for f in os.listdir(os.path.join(root, "docs")) if f.endswith(".md"))
    index = source_index(root)
    for doc in docs:
        with open(os.path.join(root, doc), encoding="utf-8") as f:
            text = f.read()
        check_links(root, doc, text)
        check_paths(root, doc, text)
        check_members(root, doc, text, index)
    if a.anamorph:
        check_cli(root, a.anamorph)
    if a.studio:
        check_studio(root, a.studio)
    for p in pending:
        print(p)
    for p in problems:
        print(p)
    checked = ", ".join(docs)
    if problems:
        print(f"check-docs: {len(problems)} problem(s) in {checked}")
        return 1
    print(f"check-docs: OK ({checked})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
