<?xml version="1.0" encoding="UTF-8"?>
<oem id="CCSDS_OEM_VERS" version="3.0">
  <header>
    <COMMENT>camera OEM: written by ccsds-ndm for raffaello's outside check</COMMENT>
    <CREATION_DATE>2026-04-14T08:00:00.000</CREATION_DATE>
    <ORIGINATOR>RAFFAELLO CCSDS-NDM CHECK</ORIGINATOR>
    <MESSAGE_ID>RCHK-CAMERA-OEM-0001</MESSAGE_ID>
  </header>
  <body>
    <segment>
      <metadata>
        <COMMENT>probe relative to the asteroid centre, ballistic fly-by</COMMENT>
        <OBJECT_NAME>PROBE-1</OBJECT_NAME>
        <OBJECT_ID>2026-042A</OBJECT_ID>
        <CENTER_NAME>ASTEROID-X250</CENTER_NAME>
        <REF_FRAME>EME2000</REF_FRAME>
        <TIME_SYSTEM>UTC</TIME_SYSTEM>
        <START_TIME>2026-04-14T09:00:00.000</START_TIME>
        <STOP_TIME>2026-04-14T09:40:00.000</STOP_TIME>
        <INTERPOLATION>LAGRANGE</INTERPOLATION>
        <INTERPOLATION_DEGREE>5</INTERPOLATION_DEGREE>
      </metadata>
      <data>
        <COMMENT>x y z [km] vx vy vz [km/s]</COMMENT>
        <stateVector>
          <EPOCH>2026-04-14T09:00:00.000</EPOCH>
          <X units="km">-0.47285749663701226</X>
          <Y units="km">-0.24161495776241163</Y>
          <Z units="km">0.1026060429977005</Z>
          <X_DOT units="km/s">2.0474902079772345E-05</X_DOT>
          <Y_DOT units="km/s">0.00023402920166571483</Y_DOT>
          <Z_DOT units="km/s">-8.55050358314171E-05</Z_DOT>
        </stateVector>
        <stateVector>
          <EPOCH>2026-04-14T09:01:00.000</EPOCH>
          <X units="km">-0.4716006154303993</X>
          <Y units="km">-0.2275589715044093</Y>
          <Z units="km">0.09746967925477973</Z>
          <X_DOT units="km/s">2.142800184367587E-05</X_DOT>
          <Y_DOT units="km/s">0.00023450256484170716</Y_DOT>
          <Z_DOT units="km/s">-8.570690464391533E-05</Z_DOT>
        </stateVector>
        <stateVector>
          <EPOCH>2026-04-14T09:02:00.000</EPOCH>
          <X units="km">-0.4702853021160465</X>
          <Y units="km">-0.21347480296177881</Y>
          <Z units="km">0.09232124344311615</Z>
          <X_DOT units="km/s">2.2422812315080218E-05</X_DOT>
          <Y_DOT units="km/s">0.0002349682730504688</Y_DOT>
          <Z_DOT units="km/s">-8.59073210295262E-05</Z_DOT>
        </stateVector>
        <stateVector>
          <EPOCH>2026-04-14T09:03:00.000</EPOCH>
          <X units="km">-0.46890902422908837</X>
          <Y units="km">-0.1993629740799352</Y>
          <Z units="km">0.08716084447730778</Z>
          <X_DOT units="km/s">2.3460303664900143E-05</X_DOT>
          <Y_DOT units="km/s">0.00023542420820618426</Y_DOT>
          <Z_DOT units="km/s">-8.610554777749826E-05</Z_DOT>
        </stateVector>
        <stateVector>
          <EPOCH>2026-04-14T09:04:00.000</EPOCH>
          <X units="km">-0.4674691957113497</X>
          <Y units="km">-0.18522413925828085</Y>
          <Z units="km">0.08198863759771839</Z>
          <X_DOT units="km/s">2.4541286860676107E-05</X_DOT>
          <Y_DOT units="km/s">0.00023586807341538157</Y_DOT>
          <Z_DOT units="km/s">-8.630077779380242E-05</Z_DOT>
        </stateVector>
        <stateVector>
          <EPOCH>2026-04-14T09:05:00.000</EPOCH>
          <X units="km">-0.4659631874428806</X>
          <Y units="km">-0.17105909601449928</Y>
          <Z units="km">0.0768048285712751</Z>
          <X_DOT units="km/s">2.566638062884405E-05</X_DOT>
          <Y_DOT units="km/s">0.0002362973957470536</Y_DOT>
          <Z_DOT units="km/s">-8.649213405751066E-05</Z_DOT>
        </stateVector>
        <stateVector>
          <EPOCH>2026-04-14T09:06:00.000</EPOCH>
          <X units="km">-0.46438833982200606</X>
          <Y units="km">-0.15686879536217044</Y>
          <Z units="km">0.07160967785330383</Z>
          <X_DOT units="km/s">2.683597629067875E-05</X_DOT>
          <Y_DOT units="km/s">0.00023670953313262378</Y_DOT>
          <Z_DOT units="km/s">-8.667867100714413E-05</Z_DOT>
        </stateVector>
        <stateVector>
          <EPOCH>2026-04-14T09:07:00.000</EPOCH>
          <X units="km">-0.4627419775047569</X>
          <Y units="km">-0.14265435163345505</Y>
          <Z units="km">0.06640350461665506</Z>
          <X_DOT units="km/s">2.8050201062248828E-05</X_DOT>
          <Y_DOT units="km/s">0.00023710168607517362</Y_DOT>
          <Z_DOT units="km/s">-8.685937762206388E-05</Z_DOT>
        </stateVector>
        <stateVector>
          <EPOCH>2026-04-14T09:08:00.000</EPOCH>
          <X units="km">-0.4610214263729311</X>
          <Y units="km">-0.1284170514387035</Y>
          <Z units="km">0.061186690538588155</Z>
          <X_DOT units="km/s">2.9308880618447234E-05</X_DOT>
          <Y_DOT units="km/s">0.0002374709148113312</Y_DOT>
          <Z_DOT units="km/s">-8.70331824575699E-05</Z_DOT>
        </stateVector>
        <stateVector>
          <EPOCH>2026-04-14T09:09:00.000</EPOCH>
          <X units="km">-0.45922403274537604</X>
          <Y units="km">-0.11415836141846562</Y>
          <Z units="km">0.055959683220957596</Z>
          <X_DOT units="km/s">3.0611501944477114E-05</X_DOT>
          <Y_DOT units="km/s">0.00023781416248636883</Y_DOT>
          <Z_DOT units="km/s">-8.7198960869421E-05</Z_DOT>
        </stateVector>
        <stateVector>
          <EPOCH>2026-04-14T09:10:00.000</EPOCH>
          <X units="km">-0.45734718477889763</X>
          <Y units="km">-0.09987993441359995</Y>
          <Z units="km">0.05072299910628487</Z>
          <X_DOT units="km/s">3.19571777229718E-05</X_DOT>
          <Y_DOT units="km/s">0.00023812828476484356</Y_DOT>
          <Z_DOT units="km/s">-8.735554462049937E-05</Z_DOT>
        </stateVector>
        <stateVector>
          <EPOCH>2026-04-14T09:11:00.000</EPOCH>
          <X units="km">-0.45538833592390404</X>
          <Y units="km">-0.08558361365951396</Y>
          <Z units="km">0.045477225742590485</Z>
          <X_DOT units="km/s">3.3344613714808375E-05</X_DOT>
          <Y_DOT units="km/s">0.00023841008609924225</Y_DOT>
          <Z_DOT units="km/s">-8.750173399653659E-05</Z_DOT>
        </stateVector>
        <stateVector>
          <EPOCH>2026-04-14T09:12:00.000</EPOCH>
          <X units="km">-0.4533450302069257</X>
          <Y units="km">-0.0712714346048248</Y>
          <Z units="km">0.040223023244827905</Z>
          <X_DOT units="km/s">3.477208076623459E-05</X_DOT>
          <Y_DOT units="km/s">0.0002386563626151036</Y_DOT>
          <Z_DOT units="km/s">-8.763631246763236E-05</Z_DOT>
        </stateVector>
        <stateVector>
          <EPOCH>2026-04-14T09:13:00.000</EPOCH>
          <X units="km">-0.4512149290103794</X>
          <Y units="km">-0.056945623966684</Y>
          <Z units="km">0.03496112480186836</Z>
          <X_DOT units="km/s">3.623739319071605E-05</X_DOT>
          <Y_DOT units="km/s">0.00023886395124596342</Y_DOT>
          <Z_DOT units="km/s">-8.77580638180861E-05</Z_DOT>
        </stateVector>
        <stateVector>
          <EPOCH>2026-04-14T09:14:00.000</EPOCH>
          <X units="km">-0.44899583891358247</X>
          <Y units="km">-0.04260859566807974</Y>
          <Z units="km">0.02969233608660219</Z>
          <X_DOT units="km/s">3.7737895306181665E-05</X_DOT>
          <Y_DOT units="km/s">0.00023902978437520992</Y_DOT>
          <Z_DOT units="km/s">-8.786579153165908E-05</Z_DOT>
        </stateVector>
        <stateVector>
          <EPOCH>2026-04-14T09:15:00.000</EPOCH>
          <X units="km">-0.4466857400538423</X>
          <Y units="km">-0.028262943359179428</Y>
          <Z units="km">0.024417533443961362</Z>
          <X_DOT units="km/s">3.9270457833659156E-05</X_DOT>
          <Y_DOT units="km/s">0.00023915094883257296</Y_DOT>
          <Z_DOT units="km/s">-8.795834006858656E-05</Z_DOT>
        </stateVector>
        <stateVector>
          <EPOCH>2026-04-14T09:16:00.000</EPOCH>
          <X units="km">-0.4442828143694324</X>
          <Y units="km">-0.013911429306438823</Y>
          <Z units="km">0.019137660758201093</Z>
          <X_DOT units="km/s">4.083148566280785E-05</X_DOT>
          <Y_DOT units="km/s">0.00023922474767685325</Y_DOT>
          <Z_DOT units="km/s">-8.803461751342114E-05</Z_DOT>
        </stateVector>
        <stateVector>
          <EPOCH>2026-04-14T09:17:00.000</EPOCH>
          <X units="km">-0.44178547300535287</X>
          <Y units="km">0.00044303046078709795</Y>
          <Z units="km">0.013853724936648736</Z>
          <X_DOT units="km/s">4.2416938153003926E-05</X_DOT>
          <Y_DOT units="km/s">0.0002392487628072798</Y_DOT>
          <Z_DOT units="km/s">-8.809361892097816E-05</Z_DOT>
        </stateVector>
        <stateVector>
          <EPOCH>2026-04-14T09:18:00.000</EPOCH>
          <X units="km">-0.439192382106163</X>
          <Y units="km">0.014797384728803082</Y>
          <Z units="km">0.008566789991595547</Z>
          <X_DOT units="km/s">4.4022362666677444E-05</X_DOT>
          <Y_DOT units="km/s">0.00023922091612228497</Y_DOT>
          <Z_DOT units="km/s">-8.813444955535173E-05</Z_DOT>
        </stateVector>
        <stateVector>
          <EPOCH>2026-04-14T09:19:00.000</EPOCH>
          <X units="km">-0.436502486195572</X>
          <Y units="km">0.029148469241935565</Y>
          <Z units="km">0.0032779697534532546</Z>
          <X_DOT units="km/s">4.5642941440351614E-05</X_DOT>
          <Y_DOT units="km/s">0.0002391395267264529</Y_DOT>
          <Z_DOT units="km/s">-8.815634711915544E-05</Z_DOT>
        </stateVector>
        <stateVector>
          <EPOCH>2026-04-14T09:20:00.000</EPOCH>
          <X units="km">-0.433715028356188</X>
          <Y units="km">0.043493032094302976</Y>
          <Z units="km">-0.002011580695782576</Z>
          <X_DOT units="km/s">4.727355121984712E-05</X_DOT>
          <Y_DOT units="km/s">0.00023900336161021397</Y_DOT>
          <Z_DOT units="km/s">-8.815870202098479E-05</Z_DOT>
        </stateVector>
        <stateVector>
          <EPOCH>2026-04-14T09:21:00.000</EPOCH>
          <X units="km">-0.4308295664787752</X>
          <Y units="km">0.057827761903966664</Y>
          <Z units="km">-0.007300674722602701</Z>
          <X_DOT units="km/s">4.8908834365700486E-05</X_DOT>
          <Y_DOT units="km/s">0.0002388116773196975</Y_DOT>
          <Z_DOT units="km/s">-8.814107473990236E-05</Z_DOT>
        </stateVector>
        <stateVector>
          <EPOCH>2026-04-14T09:22:00.000</EPOCH>
          <X units="km">-0.42784598494936815</X>
          <Y units="km">0.0721493181608064</Y>
          <Z units="km">-0.01258810477493547</Z>
          <X_DOT units="km/s">5.054327943060922E-05</X_DOT>
          <Y_DOT units="km/s">0.00023856425040885714</Y_DOT>
          <Z_DOT units="km/s">-8.810320942301359E-05</Z_DOT>
        </stateVector>
        <stateVector>
          <EPOCH>2026-04-14T09:23:00.000</EPOCH>
          <X units="km">-0.4247645012817941</X>
          <Y units="km">0.08645436301969167</Y>
          <Z units="km">-0.017872653699483237</Z>
          <X_DOT units="km/s">5.217130858570719E-05</X_DOT>
          <Y_DOT units="km/s">0.00023826139491725789</Y_DOT>
          <Z_DOT units="km/s">-8.804504299599942E-05</Z_DOT>
        </stateVector>
        <stateVector>
          <EPOCH>2026-04-14T09:24:00.000</EPOCH>
          <X units="km">-0.4215856673759247</X>
          <Y units="km">0.10073959372254296</Y>
          <Z units="km">-0.023153106457568202</Z>
          <X_DOT units="km/s">5.378736878763998E-05</X_DOT>
          <Y_DOT units="km/s">0.0002379039657197579</Y_DOT>
          <Z_DOT units="km/s">-8.796670926967129E-05</Z_DOT>
        </stateVector>
        <stateVector>
          <EPOCH>2026-04-14T09:25:00.000</EPOCH>
          <X units="km">-0.41831036527833865</X>
          <Y units="km">0.11500177478457432</Y>
          <Z units="km">-0.02842826192986874</Z>
          <X_DOT units="km/s">5.538602328444623E-05</X_DOT>
          <Y_DOT units="km/s">0.00023749334730527191</Y_DOT>
          <Z_DOT units="km/s">-8.786853777407541E-05</Z_DOT>
        </stateVector>
        <stateVector>
          <EPOCH>2026-04-14T09:26:00.000</EPOCH>
          <X units="km">-0.41493979752946525</X>
          <Y units="km">0.12923776907619028</Y>
          <Z units="km">-0.03369694449246463</Z>
          <X_DOT units="km/s">5.6962039988275963E-05</X_DOT>
          <Y_DOT units="km/s">0.00023703142830332397</Y_DOT>
          <Z_DOT units="km/s">-8.775104732556521E-05</Z_DOT>
        </stateVector>
        <stateVector>
          <EPOCH>2026-04-14T09:27:00.000</EPOCH>
          <X units="km">-0.411475472385821</X>
          <Y units="km">0.1434445669737843</Y>
          <Z units="km">-0.038958015055267234</Z>
          <X_DOT units="km/s">5.8510473407414677E-05</X_DOT>
          <Y_DOT units="km/s">0.0002365205628242218</Y_DOT>
          <Z_DOT units="km/s">-8.761493460837555E-05</Z_DOT>
        </stateVector>
        <stateVector>
          <EPOCH>2026-04-14T09:28:00.000</EPOCH>
          <X units="km">-0.4079191843938913</X>
          <Y units="km">0.15761931283723446</Y>
          <Z units="km">-0.04421038127860552</Z>
          <X_DOT units="km/s">6.0026737214792926E-05</X_DOT>
          <Y_DOT units="km/s">0.00023596352034724045</Y_DOT>
          <Z_DOT units="km/s">-8.746105830684395E-05</Z_DOT>
        </stateVector>
        <stateVector>
          <EPOCH>2026-04-14T09:29:00.000</EPOCH>
          <X units="km">-0.4042729909513261</X>
          <Y units="km">0.17175932819278417</Y>
          <Z units="km">-0.04945300672252353</Z>
          <X_DOT units="km/s">6.150666509823185E-05</X_DOT>
          <Y_DOT units="km/s">0.00023536342642593156</Y_DOT>
          <Z_DOT units="km/s">-8.72904195363299E-05</Z_DOT>
        </stateVector>
        <stateVector>
          <EPOCH>2026-04-14T09:30:00.000</EPOCH>
          <X units="km">-0.40053918561199103</X>
          <Y units="km">0.1858621311479136</Y>
          <Z units="km">-0.054684918733145516</Z>
          <X_DOT units="km/s">6.294655823458166E-05</X_DOT>
          <Y_DOT units="km/s">0.00023472369684094752</Y_DOT>
          <Z_DOT units="km/s">-8.710413947398112E-05</Z_DOT>
        </stateVector>
        <stateVector>
          <EPOCH>2026-04-14T09:31:00.000</EPOCH>
          <X units="km">-0.3967202689682018</X>
          <Y units="km">0.19992545172865472</Y>
          <Z units="km">-0.05990521492743664</Z>
          <X_DOT units="km/s">6.434321849102371E-05</X_DOT>
          <Y_DOT units="km/s">0.00023404796799873987</Y_DOT>
          <Z_DOT units="km/s">-8.690343517554578E-05</Z_DOT>
        </stateVector>
        <stateVector>
          <EPOCH>2026-04-14T09:32:00.000</EPOCH>
          <X units="km">-0.3928189179743271</X>
          <Y units="km">0.21394724299790494</Y>
          <Z units="km">-0.06511306819765819</Z>
          <X_DOT units="km/s">6.569396721591411E-05</X_DOT>
          <Y_DOT units="km/s">0.00023334002635017057</Y_DOT>
          <Z_DOT units="km/s">-8.66895945796888E-05</Z_DOT>
        </stateVector>
        <stateVector>
          <EPOCH>2026-04-14T09:33:00.000</EPOCH>
          <X units="km">-0.3888379545628557</X>
          <Y units="km">0.22792568797461302</Y>
          <Z units="km">-0.07030773021572673</Z>
          <X_DOT units="km/s">6.699665017882127E-05</X_DOT>
          <Y_DOT units="km/s">0.0002326037394062872</Y_DOT>
          <Z_DOT units="km/s">-8.64639516520403E-05</Z_DOT>
        </stateVector>
        <stateVector>
          <EPOCH>2026-04-14T09:34:00.000</EPOCH>
          <X units="km">-0.38478031435214244</X>
          <Y units="km">0.2418592025188943</Y>
          <Z units="km">-0.07548853347196972</Z>
          <X_DOT units="km/s">6.824962980765743E-05</X_DOT>
          <Y_DOT units="km/s">0.00023184299059354427</Y_DOT>
          <Z_DOT units="km/s">-8.622786251840736E-05</Z_DOT>
        </stateVector>
        <stateVector>
          <EPOCH>2026-04-14T09:35:00.000</EPOCH>
          <X units="km">-0.38064901616198943</X>
          <Y units="km">0.2557464344701179</Y>
          <Z units="km">-0.0806548919296388</Z>
          <X_DOT units="km/s">6.945176631916586E-05</X_DOT>
          <Y_DOT units="km/s">0.00023106161976051604</Y_DOT>
          <Z_DOT units="km/s">-8.598268329480692E-05</Z_DOT>
        </stateVector>
        <stateVector>
          <EPOCH>2026-04-14T09:36:00.000</EPOCH>
          <X units="km">-0.37644713294780857</X>
          <Y units="km">0.2695862594194718</Y>
          <Z units="km">-0.08580630041413308</Z>
          <X_DOT units="km/s">7.060238963397897E-05</X_DOT>
          <Y_DOT units="km/s">0.00023026337066812486</Y_DOT>
          <Z_DOT units="km/s">-8.572975015728566E-05</Z_DOT>
        </stateVector>
        <stateVector>
          <EPOCH>2026-04-14T09:37:00.000</EPOCH>
          <X units="km">-0.3721777646456024</X>
          <Y units="km">0.2833777735637553</Y>
          <Z units="km">-0.09094233288330468</Z>
          <X_DOT units="km/s">7.170126411139025E-05</X_DOT>
          <Y_DOT units="km/s">0.00022945184630828038</Y_DOT>
          <Z_DOT units="km/s">-8.547036202243228E-05</Z_DOT>
        </stateVector>
        <stateVector>
          <EPOCH>2026-04-14T09:38:00.000</EPOCH>
          <X units="km">-0.36784401329701305</X>
          <Y units="km">0.29712028412387337</Y>
          <Z units="km">-0.09606263974243134</Z>
          <X_DOT units="km/s">7.274854814703524E-05</X_DOT>
          <Y_DOT units="km/s">0.00022863047243740786</Y_DOT>
          <Z_DOT units="km/s">-8.520576604352733E-05</Z_DOT>
        </stateVector>
        <stateVector>
          <EPOCH>2026-04-14T09:39:00.000</EPOCH>
          <X units="km">-0.3634489607037428</X>
          <Y units="km">0.31081329782227063</Y>
          <Z units="km">-0.10116694437515378</Z>
          <X_DOT units="km/s">7.374475057268567E-05</X_DOT>
          <Y_DOT units="km/s">0.00022780246930827116</Y_DOT>
          <Z_DOT units="km/s">-8.49371459778304E-05</Z_DOT>
        </stateVector>
        <stateVector>
          <EPOCH>2026-04-14T09:40:00.000</EPOCH>
          <X units="km">-0.3589956487495623</X>
          <Y units="km">0.324456507902239</Y>
          <Z units="km">-0.10625503906109479</Z>
          <X_DOT units="km/s">7.469068560961245E-05</X_DOT>
          <Y_DOT units="km/s">0.00022697083125243627</Y_DOT>
          <Z_DOT units="km/s">-8.466561335450942E-05</Z_DOT>
        </stateVector>
      </data>
    </segment>
  </body>
</oem>
