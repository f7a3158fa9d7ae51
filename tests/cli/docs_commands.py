"""Extract the granpipe commands shown in docs/*.md and README.md and run them.

A command is a line of a code block (fenced, or indented by 4 spaces) whose first word, after an
optional "$ " prompt and "build/bin/", is `granpipe`; a line with an open quote continues on the
next. The conventions (CONTRIBUTING.md, "Docs"):
  - a fenced yaml block whose first line is "# NAME.yaml" is written to NAME.yaml first, so the
    commands after it can use it;
  - placeholders are substituted from PLACEHOLDERS below (FILE, TASK, STAGE, ...);
  - a synopsis line ("[--opt]", "a | b", "...") and a line commented "# (not run)" are listed,
    not run;
  - a command on a DEM pipeline or its tasks (pipelines/..., heap, tumbler, ...) needs the
    quickstart store (or a line commented "# (quickstart)", such as one that uses a file an
    earlier quickstart command wrote): it runs only with --quickstart (the dem-slow test), else
    it is listed.
Commands run in document order, each file in a fresh workspace holding a copy of pipelines/, with
`granpipe` and `build/bin/granpipe` being the binary under test. Exit 1 if any fails.
Usage: docs_commands.py GRANPIPE SOURCE_DIR WORKDIR [--quickstart]
"""
import glob, os, re, shlex, shutil, subprocess, sys

PLACEHOLDERS = {
    "FILE": "sweep.yaml", "PIPELINE": "sweep.yaml", "TASK": "mix[R_rho=2,c_bar=0.1]",
    "STAGE": "mixture", "SQL": "'SELECT 1'", "FILE.tar": "results.tar", "DIR": ".granpipe",
}
BASE = """name: base
sweep:
  R_rho: [1.5, 2]
  c_bar: [0.1, 0.3]
stages:
  mix:
    use: mixture
    with: { d_l: 3.0e-3, R_d: 1.5, R_rho: ${R_rho}, c_l: ${c_bar} }
"""
QUICKSTART = re.compile(r"pipelines/|\b(export|show|lineage|path|archive export \S+) "
                        r"(tumbler|heap|fit|tbin|binned|check|report)\b")
SYNOPSIS = re.compile(r"\[-|\[[A-Z]|\.\.\.|\s\|\s|\bSTAGE \||\| [a-z]")


def blocks(path):
    """(line number, text) of every code-block line, and the yaml files to write."""
    lines = open(path, encoding="utf-8").read().split("\n")
    out, files, fence, fence_lang, buf = [], {}, False, "", []
    for i, l in enumerate(lines, 1):
        if l.lstrip().startswith("```"):
            if fence and fence_lang in ("yaml", "yml") and buf and re.match(r"#\s*(\S+\.ya?ml)\s*$", buf[0][1]):
                files[re.match(r"#\s*(\S+\.ya?ml)", buf[0][1]).group(1)] = "\n".join(b for _, b in buf) + "\n"
            fence = not fence
            fence_lang = l.strip()[3:].strip() if fence else ""
            buf = []
            continue
        if fence:
            buf.append((i, l))
            if fence_lang in ("", "sh", "bash", "console", "shell"):
                out.append((i, l))
        elif l.startswith("    "):
            out.append((i, l[4:]))
    return out, files


def commands(path):
    lines, files = blocks(path)
    cmds, k = [], 0
    while k < len(lines):
        n, text = lines[k]
        s = text.strip()
        if s.startswith("$ "):
            s = s[2:]
        if s.startswith("build/bin/granpipe "):
            s = s[len("build/bin/"):]
        if not s.startswith("granpipe "):
            k += 1
            continue
        while True:  # join continuation lines while a quote is open
            try:
                shlex.split(s, comments=True)
                break
            except ValueError:
                k += 1
                if k >= len(lines):
                    break
                s += "\n" + lines[k][1]
        k += 1
        cmds.append((n, s))
    return cmds, files


def strip_comment(cmd):
    lex = shlex.shlex(cmd, posix=True, punctuation_chars=False)
    lex.whitespace_split, lex.commenters = True, ""
    out, q = [], None
    for i, ch in enumerate(cmd):  # the first # outside quotes starts the comment
        if q:
            q = None if ch == q else q
        elif ch in "'\"":
            q = ch
        elif ch == "#" and (i == 0 or cmd[i - 1].isspace()):
            return cmd[:i].rstrip(), cmd[i:]
    return cmd.rstrip(), ""


def main():
    gp, src, work = sys.argv[1:4]
    quick = "--quickstart" in sys.argv[4:]
    bindir = os.path.join(work, "bin")
    os.makedirs(bindir, exist_ok=True)
    link = os.path.join(bindir, "granpipe")
    if not os.path.exists(link):
        os.symlink(gp, link)
    env = dict(os.environ, PATH=bindir + os.pathsep + os.environ["PATH"], GRANPIPE_NO_TTY="1")
    # the store every file's commands start from: a small mixture sweep, run into a copy of the
    # quickstart's store with --quickstart (WORK/quickstart holds the store the caller made with
    # pipelines/quickstart.yaml)
    base = os.path.join(work, "base", ".granpipe")
    if not os.path.isdir(base):
        os.makedirs(os.path.dirname(base), exist_ok=True)
        if quick:
            qs = os.path.join(work, "quickstart", ".granpipe")
            if not os.path.isdir(qs):
                print(f"no quickstart store at {qs}")
                return 1
            shutil.copytree(qs, base, symlinks=True)
        open(os.path.join(os.path.dirname(base), "base.yaml"), "w").write(BASE)
        subprocess.run(["granpipe", "run", "base.yaml"], cwd=os.path.dirname(base), env=env, check=True,
                       capture_output=True)
    docs = sorted(glob.glob(os.path.join(src, "docs", "*.md"))) + [os.path.join(src, "README.md")]
    failed, ran, listed = [], 0, []
    for doc in docs:
        rel = os.path.relpath(doc, src)
        cmds, files = commands(doc)
        if not cmds:
            continue
        ws = os.path.join(work, rel.replace("/", "_"))
        shutil.rmtree(ws, ignore_errors=True)
        shutil.copytree(os.path.join(src, "pipelines"), os.path.join(ws, "pipelines"))
        os.makedirs(os.path.join(ws, "build", "bin"))
        os.symlink(gp, os.path.join(ws, "build", "bin", "granpipe"))
        shutil.copytree(base, os.path.join(ws, ".granpipe"), symlinks=True)
        for name, text in files.items():
            open(os.path.join(ws, name), "w").write(text)
        for n, raw in cmds:
            cmd, comment = strip_comment(raw)
            where = f"{rel}:{n}"
            if "(not run)" in comment:
                listed.append((where, "marked (not run)", cmd))
                continue
            bare = re.sub(r"'[^']*'|\"[^\"]*\"", "''", cmd)  # quoted text is not synopsis
            if SYNOPSIS.search(bare) or re.search(r"\s\(\w", bare):
                listed.append((where, "synopsis", cmd))
                continue
            for ph, val in PLACEHOLDERS.items():
                cmd = re.sub(r"(?<![\w.\-])" + re.escape(ph) + r"(?![\w.\-])", val, cmd)
            if (QUICKSTART.search(cmd) or "(quickstart)" in comment) and not quick:
                listed.append((where, "needs the quickstart store (ctest -L dem-slow)", cmd))
                continue
            p = subprocess.run(["bash", "-c", cmd], cwd=ws, env=env, capture_output=True, text=True, timeout=900)
            ran += 1
            status = "ok  " if p.returncode == 0 else "FAIL"
            print(f"{status} {where}: {cmd.splitlines()[0][:100]}")
            if p.returncode != 0:
                failed.append((where, cmd, p.returncode, (p.stderr or p.stdout).strip()[-600:]))
    for where, why, cmd in listed:
        print(f"not run ({why}) {where}: {cmd.splitlines()[0][:100]}")
    for where, cmd, rc, err in failed:
        print(f"\nFAILED {where} (exit {rc}): {cmd}\n{err}")
    print(f"\n{ran} doc commands run, {len(failed)} failed, {len(listed)} not run")
    return 1 if failed or ran == 0 else 0


if __name__ == "__main__":
    sys.exit(main())
