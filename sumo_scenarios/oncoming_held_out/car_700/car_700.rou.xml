<?xml version="1.0" encoding="UTF-8"?>
<!-- car_700: held out from the oncoming tier, which no learner trains on: the slow car against 700 oncoming cars an hour (the tier trains at 300 and 500). -->
<routes xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/routes_file.xsd">
    <!-- The demonstrator: SUMO's SL2015 sublane driver, passing through the opposite lane
         at lcOpposite 1.5 (its best on the tier's validation seeds: python -m
         bench.lc_opposite); it sees every oncoming car, however far or hidden. -->
    <vType id="expert" vClass="passenger" length="4.5" width="1.8" maxSpeed="15.0" accel="3.0" decel="6.0"
           sigma="0.0" laneChangeModel="SL2015" latAlignment="center" maxSpeedLat="1.5"
           lcSpeedGain="10.0" lcOpposite="1.5" lcOvertakeRight="0">
        <param key="aif.role" value="expert"/>
    </vType>
    <vType id="learner" vClass="passenger" length="4.5" width="1.8" maxSpeed="15.0" accel="3.0" decel="6.0"
           sigma="0.0" laneChangeModel="SL2015" latAlignment="center" maxSpeedLat="3.0" lcAccelLat="50">
        <param key="aif.role" value="learner"/>
    </vType>
    <vType id="object" vClass="passenger" length="4.5" width="1.8" maxSpeed="11.0" sigma="0.0"
           laneChangeModel="SL2015" latAlignment="center" maxSpeedLat="0.3"
           lcStrategic="-1" lcSpeedGain="0" lcKeepRight="0" lcCooperative="-1" lcSublane="0">
        <param key="aif.role" value="object"/>
    </vType>
    <!-- Oncoming drivers: SUMO's own, keeping their lane, at 0.75 of the 20 m/s limit on
         average (15 m/s, deviation 2 m/s, between 10 and 20 m/s). -->
    <vType id="oncoming" vClass="passenger" length="4.5" width="1.8" maxSpeed="20.0" sigma="0.0"
           speedFactor="normc(0.75,0.1,0.5,1.0)" laneChangeModel="SL2015" latAlignment="center"
           lcStrategic="-1" lcSpeedGain="0" lcKeepRight="0" lcCooperative="-1">
        <param key="aif.role" value="oncoming"/>
    </vType>
    <route id="ahead" edges="road"/>
    <route id="back" edges="-road"/>
    <vehicle id="ego" type="learner" route="ahead" depart="0" departLane="0" departPos="20" departSpeed="10">
        <param key="aif.start.pos_m" value="10 30"/>
        <param key="aif.start.speed_mps" value="7 10"/>
        <param key="aif.success_margin_m" value="10"/>
        <param key="aif.time_limit_s" value="90"/>
        <param key="aif.sight_m" value="400"/>
    </vehicle>
    <vehicle id="obj0" type="object" route="ahead" depart="0" departLane="0" departPos="50" departSpeed="9">
        <param key="aif.start.gap_m" value="20 35"/>
        <param key="aif.start.speed_mps" value="7 10"/>
    </vehicle>
    <flow id="oncoming" type="oncoming" route="back" begin="0" end="3600" vehsPerHour="700"
          departLane="0" departSpeed="desired"/>
</routes>
