//! What the reader tests that scan a whole MCAP share: a visitor that only counts, and a
//! synthetic flight as the crate's writer writes it. Needs `mod common;` beside it.

/// A scan visitor that only lets the scan count the messages.
pub struct Count;

impl dnnctl_logs::container::Visitor for Count {
    fn channel(
        &mut self,
        _: &dnnctl_logs::container::ChannelRec,
    ) -> Result<(), dnnctl_logs::LogError> {
        Ok(())
    }
    fn message(
        &mut self,
        _: &dnnctl_logs::container::Message<'_>,
    ) -> Result<(), dnnctl_logs::LogError> {
        Ok(())
    }
}

/// A synthetic flight as the crate's writer writes it (zstd chunks, CRCs, indexes, statistics).
pub fn flight_mcap(seconds: f64) -> Vec<u8> {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("f.mcap");
    let (poses, steps) = crate::common::synthetic_flight(seconds);
    let mut w = dnnctl_logs::Ros2McapWriter::create(&path, &Default::default()).unwrap();
    crate::common::write_flight(&mut w, &poses, &steps);
    w.finish().unwrap();
    std::fs::read(&path).unwrap()
}
