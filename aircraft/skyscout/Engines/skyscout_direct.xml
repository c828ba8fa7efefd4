<?xml version="1.0"?>
<!-- Thrust computed directly from the engine output (no propeller rpm state: see skyscout_motor.xml). -->
<direct name="skyscout_direct">
</direct>
