#!/usr/bin/env bash
# The docs are a reference, not a lab notebook. Fails (exit 1), printing file:line and the text,
# where README.md, ARCHITECTURE.md, BENCHMARKS.md, docs/*.md or a Rust file under app/, pipeline/, render/
# or tests/ tells dated narrative: a numbered working session, "until session ...", "this
# hour", "a slow hour", "the previous code" (the patterns below). How a figure was reached goes in CHANGELOG.md
# (exempt) or a commit message. Run from anywhere: `bash scripts/check_docs.sh`.
set -euo pipefail
cd "$(dirname "$0")/.."

patterns=(
    'sessions? ?[0-9]+'
    'sessions? [0-9]+-[0-9]+'
    'until session'
    'this session'
    'earlier sessions?'
    'this hour'
    'a slow hour'
    'a slower hour'
    'faster hour'
    'the previous code'
)
regex=$(IFS='|'; echo "${patterns[*]}")

docs=(README.md ARCHITECTURE.md BENCHMARKS.md docs/batch.md docs/conventions.md docs/models.md)
code_dirs=(app pipeline render tests)
for path in "${docs[@]}" "${code_dirs[@]}"; do
    if [[ ! -e $path ]]; then
        echo "check_docs: $path is missing" >&2
        exit 1
    fi
done

# grep exits 0 on a match, 1 on none, 2 on an error: only 1 is a clean pass.
search() {
    local rc=0
    grep "$@" || rc=$?
    if [[ $rc -gt 1 ]]; then
        echo "check_docs: grep failed ($rc)" >&2
        exit 2
    fi
}

hits=$(
    search -nHiE -- "$regex" "${docs[@]}"
    search -rnHIiE --include='*.rs' --exclude-dir=target -- "$regex" "${code_dirs[@]}"
)

if [[ -n $hits ]]; then
    echo "$hits"
    count=$(printf '%s\n' "$hits" | wc -l)
    echo "check_docs: $count line(s) of dated narrative (session numbers, \"this hour\", \"the previous code\"):" >&2
    echo "  say what the code does and what a figure is now; history goes in CHANGELOG.md" >&2
    exit 1
fi
echo "check_docs: no dated narrative in the docs or the code's comments"
