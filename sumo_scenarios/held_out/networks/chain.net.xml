<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-16T20:47:56.594871+00:00 by Eclipse SUMO netconvert 1.28.0
<netconvertConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="chain.nod.xml"/>
        <edge-files value="chain.edg.xml"/>
    </input>

    <output>
        <output-file value="chain.net.xml"/>
    </output>

    <junctions>
        <no-turnarounds value="true"/>
    </junctions>

</netconvertConfiguration>
-->

<net version="1.20" junctionCornerDetail="5" limitTurnSpeed="5.50" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/net_file.xsd">

    <location netOffset="0.00,150.00" convBoundary="0.00,0.00,1050.00,150.00" origBoundary="0.00,-150.00,1050.00,0.00" projParameter="!"/>

    <edge id=":j1_0" function="internal">
        <lane id=":j1_0_0" index="0" speed="7.00" length="7.99" width="3.20" shape="348.47,140.36 349.43,142.48 350.69,143.99 352.26,144.90 354.12,145.20"/>
    </edge>
    <edge id=":j1_1" function="internal">
        <lane id=":j1_1_0" index="0" speed="20.00" length="9.14" width="3.20" shape="344.98,145.20 354.12,145.20"/>
        <lane id=":j1_1_1" index="1" speed="20.00" length="9.14" width="3.20" shape="344.98,148.40 354.12,148.40"/>
    </edge>
    <edge id=":j2_0" function="internal">
        <lane id=":j2_0_0" index="0" speed="7.00" length="7.99" width="3.20" shape="698.47,140.36 699.43,142.48 700.69,143.99 702.26,144.90 704.12,145.20"/>
    </edge>
    <edge id=":j2_1" function="internal">
        <lane id=":j2_1_0" index="0" speed="20.00" length="9.14" width="3.20" shape="694.98,145.20 704.12,145.20"/>
        <lane id=":j2_1_1" index="1" speed="20.00" length="9.14" width="3.20" shape="694.98,148.40 704.12,148.40"/>
    </edge>

    <edge id="a" from="start" to="j1" priority="2">
        <lane id="a_0" index="0" speed="20.00" length="344.98" width="3.20" shape="0.00,145.20 344.98,145.20"/>
        <lane id="a_1" index="1" speed="20.00" length="344.98" width="3.20" shape="0.00,148.40 344.98,148.40"/>
    </edge>
    <edge id="b" from="j1" to="j2" priority="2">
        <lane id="b_0" index="0" speed="20.00" length="340.86" width="3.20" shape="354.12,145.20 694.98,145.20"/>
        <lane id="b_1" index="1" speed="20.00" length="340.86" width="3.20" shape="354.12,148.40 694.98,148.40"/>
    </edge>
    <edge id="c" from="j2" to="end" priority="2">
        <lane id="c_0" index="0" speed="20.00" length="345.88" width="3.20" shape="704.12,145.20 1050.00,145.20"/>
        <lane id="c_1" index="1" speed="20.00" length="345.88" width="3.20" shape="704.12,148.40 1050.00,148.40"/>
    </edge>
    <edge id="side1" from="s1" to="j1" priority="1">
        <lane id="side1_0" index="0" speed="13.90" length="148.48" width="3.20" shape="301.52,-0.51 348.47,140.36"/>
    </edge>
    <edge id="side2" from="s2" to="j2" priority="1">
        <lane id="side2_0" index="0" speed="13.90" length="148.48" width="3.20" shape="651.52,-0.51 698.47,140.36"/>
    </edge>

    <junction id="end" type="dead_end" x="1050.00" y="150.00" incLanes="c_0 c_1" intLanes="" shape="1050.00,143.60 1050.00,150.00"/>
    <junction id="j1" type="priority" x="350.00" y="150.00" incLanes="side1_0 a_0 a_1" intLanes=":j1_0_0 :j1_1_0 :j1_1_1" shape="354.12,150.00 354.12,143.60 352.38,143.18 351.65,142.66 351.00,141.93 350.45,141.00 349.99,139.85 346.95,140.86 347.14,142.38 346.92,142.92 346.48,143.30 345.84,143.52 344.98,143.60 344.98,150.00">
        <request index="0" response="110" foes="110" cont="0"/>
        <request index="1" response="000" foes="001" cont="0"/>
        <request index="2" response="000" foes="001" cont="0"/>
    </junction>
    <junction id="j2" type="priority" x="700.00" y="150.00" incLanes="side2_0 b_0 b_1" intLanes=":j2_0_0 :j2_1_0 :j2_1_1" shape="704.12,150.00 704.12,143.60 702.38,143.18 701.65,142.66 701.00,141.93 700.45,141.00 699.99,139.85 696.95,140.86 697.14,142.38 696.92,142.92 696.48,143.30 695.84,143.52 694.98,143.60 694.98,150.00">
        <request index="0" response="110" foes="110" cont="0"/>
        <request index="1" response="000" foes="001" cont="0"/>
        <request index="2" response="000" foes="001" cont="0"/>
    </junction>
    <junction id="s1" type="dead_end" x="300.00" y="0.00" incLanes="" intLanes="" shape="300.00,-0.00 303.04,-1.01"/>
    <junction id="s2" type="dead_end" x="650.00" y="0.00" incLanes="" intLanes="" shape="650.00,-0.00 653.04,-1.01"/>
    <junction id="start" type="dead_end" x="0.00" y="150.00" incLanes="" intLanes="" shape="0.00,150.00 0.00,143.60"/>

    <connection from="a" to="b" fromLane="0" toLane="0" via=":j1_1_0" dir="s" state="M"/>
    <connection from="a" to="b" fromLane="1" toLane="1" via=":j1_1_1" dir="s" state="M"/>
    <connection from="b" to="c" fromLane="0" toLane="0" via=":j2_1_0" dir="s" state="M"/>
    <connection from="b" to="c" fromLane="1" toLane="1" via=":j2_1_1" dir="s" state="M"/>
    <connection from="side1" to="b" fromLane="0" toLane="0" via=":j1_0_0" dir="r" state="m"/>
    <connection from="side2" to="c" fromLane="0" toLane="0" via=":j2_0_0" dir="r" state="m"/>

    <connection from=":j1_0" to="b" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":j1_1" to="b" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":j1_1" to="b" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":j2_0" to="c" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":j2_1" to="c" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":j2_1" to="c" fromLane="1" toLane="1" dir="s" state="M"/>

</net>
