//! Times the phases of an ingest on the files given: `cargo run --release --example phases -- FILES`.
use std::time::Instant;

use dnnctl_logs::mcap_in::{scan, ChannelRec, McapVisitor};

struct Count(u64);
impl McapVisitor for Count {
    fn channel(&mut self, _: &ChannelRec) -> Result<(), dnnctl_logs::LogError> {
        Ok(())
    }
    fn message(
        &mut self,
        _: u16,
        _: &mcap::records::MessageHeader,
        d: &[u8],
    ) -> Result<(), dnnctl_logs::LogError> {
        self.0 += d.len() as u64;
        Ok(())
    }
}

fn main() {
    let files: Vec<std::path::PathBuf> = std::env::args().skip(1).map(Into::into).collect();
    let t = Instant::now();
    let bytes: Vec<Vec<u8>> = files.iter().map(|f| std::fs::read(f).unwrap()).collect();
    println!("read {:?}", t.elapsed());
    let t = Instant::now();
    for b in &bytes {
        let _ = dnnctl_logs::dataset::sha256_hex(b);
    }
    println!("sha {:?}", t.elapsed());
    let t = Instant::now();
    let mut n = 0;
    for (f, b) in files.iter().zip(&bytes) {
        let mut c = Count(0);
        n += scan(f, b, false, &mut c).unwrap().messages;
    }
    println!("scan {:?} ({n} messages)", t.elapsed());
    let t = Instant::now();
    let m = dnnctl_logs::Mapping::default();
    let mut series = Vec::new();
    for f in &files {
        series.push(
            dnnctl_logs::extract::read_mcap_log(
                "x",
                std::slice::from_ref(f),
                &m,
                false,
                &mut |_| {},
            )
            .unwrap()
            .0,
        );
    }
    println!("extract {:?}", t.elapsed());
    let t = Instant::now();
    for s in &series {
        let _ = dnnctl_logs::resample::resample(s, &m.options).unwrap();
    }
    println!("resample {:?}", t.elapsed());
}
