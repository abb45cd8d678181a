//! The GloVe subset cache: the text file is streamed once per vocabulary; the next load
//! reads the cached subset, and a changed GloVe file or vocabulary is read afresh.

use std::collections::HashSet;

use regseg_model::import_reference::{glove_cache_path, load_word_vectors_cached_in};

#[test]
fn the_subset_is_cached_per_file_and_vocabulary() {
    let dir = tempfile::tempdir().unwrap();
    let home = dir.path().join("glove-cache");
    let glove = dir.path().join("glove.txt");
    let load = |vocab| load_word_vectors_cached_in(&home, &glove, 4, Some(vocab));
    let line = |w: &str, v: f32| format!("{w} {}\n", vec![v.to_string(); 4].join(" "));
    std::fs::write(
        &glove,
        [line("car", 1.0), line("van", 2.0), line("tree", 3.0)].concat(),
    )
    .unwrap();
    let vocab: HashSet<String> = ["car", "van", "bus"].map(String::from).into();

    let first = load(&vocab).unwrap();
    assert_eq!(first.vector("van"), Some(&[2.0f32; 4][..]));
    assert!(
        first.vector("tree").is_none(),
        "only the vocabulary is kept"
    );
    let cache = glove_cache_path(&home, &glove, 4, &vocab).unwrap();
    assert!(
        cache.exists(),
        "the subset was cached at {}",
        cache.display()
    );
    let again = load(&vocab).unwrap();
    assert_eq!(again, first);

    // Another vocabulary, or a changed GloVe file, has another cache entry.
    let other: HashSet<String> = ["car"].map(String::from).into();
    assert_ne!(glove_cache_path(&home, &glove, 4, &other).unwrap(), cache);
    std::fs::write(&glove, [line("car", 5.0), line("van", 6.0)].concat()).unwrap();
    let changed = load(&vocab).unwrap();
    assert_eq!(changed.vector("car"), Some(&[5.0f32; 4][..]));
}
