#!/bin/bash
# The test build after a change to the library (src/lib.rs touched): 16 integration-test
# binaries (main at HEAD) against one (the grouped worktree), alternating, 3 rounds.
for round in 1 2 3; do
  for layout in separate grouped; do
    if [ $layout = separate ]; then dir=/work/main; tgt=/work/main/target; else dir=/tmp/grouped; tgt=/tmp/groupedtarget; fi
    cd $dir && touch src/lib.rs
    s=$(date +%s.%N)
    CARGO_TARGET_DIR=$tgt cargo test --release --no-run >/dev/null 2>&1
    e=$(date +%s.%N)
    echo "$round $layout $(python3 -c "print(round($e-$s,1))") s"
  done
done
