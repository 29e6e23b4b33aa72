fn main() {
    eprintln!("babbled: the daemon arrives with issue #3; use `babble-sim experiment` meanwhile");
    std::process::exit(2);
}
