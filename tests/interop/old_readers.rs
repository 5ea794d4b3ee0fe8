//! The dataset read by older third-party readers still in wide use: pyarrow 14 and pandas 2.1
//! (Debian's), in the venv `.venv-pyarrow14` that `scripts/test.sh` sets up from
//! `tests/python/requirements-pyarrow14.txt` (or `DNNCTL_PYTHON_PYARROW14`). Before, their
//! string columns were `string_view`, which pyarrow 14 refuses ("Unrecognized type: 24").

use std::path::PathBuf;
use std::process::Command;

use crate::util::{ok, repo_root, small_dataset, tempdir};

fn old_python() -> Command {
    let exe = std::env::var_os("DNNCTL_PYTHON_PYARROW14")
        .map(PathBuf::from)
        .unwrap_or_else(|| repo_root().join(".venv-pyarrow14/bin/python"));
    assert!(
        exe.exists(),
        "pyarrow 14 interpreter not found at {} (run the tests with scripts/test.sh, which sets it up)",
        exe.display()
    );
    Command::new(exe)
}

#[test]
fn pyarrow_14_and_pandas_2_1_read_the_dataset() {
    let dir = tempdir();
    let ds = small_dataset(dir.path());
    let code = "import sys, pyarrow, pyarrow.parquet as pq, pandas as pd\n\
                t = pq.read_table(sys.argv[1])\n\
                d = pd.read_parquet(sys.argv[1])\n\
                print(pyarrow.__version__, pd.__version__, t.schema.field('axis').type, \
                t.schema.field('log').type, len(d), sorted(d['axis'].unique()), str(d['segment'].dtype))";
    let out = ok(old_python().args(["-c", code]).arg(&ds));
    let s = String::from_utf8_lossy(&out.stdout);
    let words: Vec<&str> = s.split_whitespace().collect();
    assert_eq!(
        &words[..4],
        ["14.0.2", "2.1.4", "large_string", "large_string"],
        "{s}"
    );
    assert!(s.contains("['x', 'y', 'z'] uint32"), "{s}");
}
