fn main() {
    println!("servoscope");
}
