fn main() {
    eprintln!("babblectl: the CLI arrives with issue #6");
    std::process::exit(2);
}
